#include "harrier/services/security.hpp"

#include <openssl/bio.h>
#include <openssl/err.h>
#include <openssl/pem.h>
#include <openssl/pkcs7.h>
#include <openssl/x509.h>
#include <openssl/x509_vfy.h>
#include <tinyxml2.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>

namespace harrier::services {
namespace {

template <typename T, void (*Free)(T*)>
struct Deleter {
  void operator()(T* p) const { Free(p); }
};
using Bio = std::unique_ptr<BIO, Deleter<BIO, BIO_free_all>>;
using X509Ptr = std::unique_ptr<X509, Deleter<X509, X509_free>>;
using Key = std::unique_ptr<EVP_PKEY, Deleter<EVP_PKEY, EVP_PKEY_free>>;
using Store = std::unique_ptr<X509_STORE, Deleter<X509_STORE, X509_STORE_free>>;
using StoreCtx = std::unique_ptr<X509_STORE_CTX, Deleter<X509_STORE_CTX, X509_STORE_CTX_free>>;
using Pkcs7 = std::unique_ptr<PKCS7, Deleter<PKCS7, PKCS7_free>>;
using Crl = std::unique_ptr<X509_CRL, Deleter<X509_CRL, X509_CRL_free>>;

[[noreturn]] void Refuse(const std::string& file, const std::string& why) {
  throw SecurityError("security: " + file + ": " + why);
}

// The last OpenSSL error as text, and the queue cleared.
std::string OpenSslError() {
  const unsigned long code = ERR_get_error();
  ERR_clear_error();
  if (code == 0) return "no detail from OpenSSL";
  char text[256];
  ERR_error_string_n(code, text, sizeof(text));
  return text;
}

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) Refuse(path, std::string("cannot read (") + std::strerror(errno) + ")");
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

Bio MemoryBio(const std::string& text) {
  return Bio(BIO_new_mem_buf(text.data(), static_cast<int>(text.size())));
}

X509Ptr ReadCertificate(const std::string& path) {
  const std::string text = ReadFile(path);
  X509Ptr cert(PEM_read_bio_X509(MemoryBio(text).get(), nullptr, nullptr, nullptr));
  if (!cert) Refuse(path, "not a PEM certificate (" + OpenSslError() + ")");
  return cert;
}

// What an OpenSSL memory BIO holds, as text.
std::string BioText(BIO* bio) {
  char* data = nullptr;
  const long n = BIO_get_mem_data(bio, &data);
  return std::string(data, static_cast<std::size_t>(n));
}

std::string Print(const ASN1_TIME* time) {
  Bio out(BIO_new(BIO_s_mem()));
  ASN1_TIME_print(out.get(), time);
  return BioText(out.get());
}

std::string Rfc2253(const X509_NAME* name) {
  Bio out(BIO_new(BIO_s_mem()));
  X509_NAME_print_ex(out.get(), name, 0, XN_FLAG_RFC2253);
  return BioText(out.get());
}

void CheckDates(const std::string& path, const X509* cert, std::time_t now) {
  std::time_t t = now;
  if (X509_cmp_time(X509_get0_notBefore(cert), &t) > 0) {
    Refuse(path, "certificate not valid before " + Print(X509_get0_notBefore(cert)));
  }
  if (X509_cmp_time(X509_get0_notAfter(cert), &t) < 0) {
    Refuse(path, "certificate expired on " + Print(X509_get0_notAfter(cert)));
  }
}

Store StoreOf(X509* ca, std::time_t now) {
  Store store(X509_STORE_new());
  X509_STORE_add_cert(store.get(), ca);
  X509_VERIFY_PARAM_set_time(X509_STORE_get0_param(store.get()), now);
  return store;
}

// The CA's revocation list, its signature checked.
Crl ReadCrl(const std::string& path, X509* ca) {
  const std::string text = ReadFile(path);
  Crl crl(PEM_read_bio_X509_CRL(MemoryBio(text).get(), nullptr, nullptr, nullptr));
  if (!crl) Refuse(path, "not a PEM revocation list (" + OpenSslError() + ")");
  if (X509_CRL_verify(crl.get(), X509_get0_pubkey(ca)) != 1) {
    ERR_clear_error();
    Refuse(path, "revocation list not signed by the identity CA");
  }
  return crl;
}

// `cert` was signed by `ca`, both are valid at `now`, and `crl` (if any) does not list it.
void CheckIssuedBy(const std::string& path, X509* cert, const std::string& ca_path, X509* ca,
                   X509_CRL* crl, std::time_t now) {
  Store store = StoreOf(ca, now);
  if (crl != nullptr) {
    X509_STORE_add_crl(store.get(), crl);
    X509_STORE_set_flags(store.get(), X509_V_FLAG_CRL_CHECK);
  }
  StoreCtx ctx(X509_STORE_CTX_new());
  X509_STORE_CTX_init(ctx.get(), store.get(), cert, nullptr);
  if (X509_verify_cert(ctx.get()) != 1) {
    Refuse(path, std::string("certificate not accepted by the identity CA ") + ca_path + " (" +
                     X509_verify_cert_error_string(X509_STORE_CTX_get_error(ctx.get())) + ")");
  }
}

// The XML a CA-signed S/MIME document carries, its signature checked against `ca`.
std::string SignedContent(const std::string& path, const std::string& ca_path, X509* ca,
                          std::time_t now) {
  const std::string text = ReadFile(path);
  BIO* content_raw = nullptr;
  Pkcs7 p7(SMIME_read_PKCS7(MemoryBio(text).get(), &content_raw));
  Bio content(content_raw);
  if (!p7) Refuse(path, "not an S/MIME signed document (" + OpenSslError() + ")");
  Store store = StoreOf(ca, now);
  Bio out(BIO_new(BIO_s_mem()));
  if (PKCS7_verify(p7.get(), nullptr, store.get(), content.get(), out.get(), PKCS7_TEXT) != 1) {
    Refuse(path, "signature not made by the permissions authority " + ca_path + " (" +
                     OpenSslError() + ")");
  }
  // The signer must be the authority itself: a certificate it issued (none is meant to be)
  // would verify too.
  STACK_OF(X509)* signers = PKCS7_get0_signers(p7.get(), nullptr, 0);
  const int count = signers == nullptr ? 0 : sk_X509_num(signers);
  bool by_authority = count > 0;
  for (int i = 0; i < count; ++i) by_authority &= X509_cmp(sk_X509_value(signers, i), ca) == 0;
  sk_X509_free(signers);
  if (!by_authority) {
    Refuse(path, "signed by a certificate other than the permissions authority " + ca_path);
  }
  return BioText(out.get());
}

const char* Text(const tinyxml2::XMLElement* e) {
  return e != nullptr && e->GetText() != nullptr ? e->GetText() : "";
}

// Whether a <domains> element (ids and id ranges, OMG DDS Security 9.4.1.2.2) holds `id`.
bool DomainsHold(const tinyxml2::XMLElement* domains, int id) {
  if (domains == nullptr) return false;
  for (auto* e = domains->FirstChildElement(); e != nullptr; e = e->NextSiblingElement()) {
    if (std::strcmp(e->Name(), "id") == 0 && std::atoi(Text(e)) == id) return true;
    if (std::strcmp(e->Name(), "id_range") == 0) {
      const auto* min = e->FirstChildElement("min");
      const auto* max = e->FirstChildElement("max");
      if ((min == nullptr || std::atoi(Text(min)) <= id) &&
          (max == nullptr || id <= std::atoi(Text(max)))) {
        return true;
      }
    }
  }
  return false;
}

tinyxml2::XMLElement* Parse(tinyxml2::XMLDocument* doc, const std::string& path,
                            const std::string& xml, const char* section) {
  if (doc->Parse(xml.c_str(), xml.size()) != tinyxml2::XML_SUCCESS) {
    Refuse(path, std::string("signed content is not XML (") + doc->ErrorStr() + ")");
  }
  tinyxml2::XMLElement* root = doc->FirstChildElement("dds");
  tinyxml2::XMLElement* body = root == nullptr ? nullptr : root->FirstChildElement(section);
  if (body == nullptr) Refuse(path, std::string("no <dds><") + section + "> element");
  return body;
}

// "YYYY-MM-DDTHH:MM:SS" (UTC) as seconds since the epoch; -1 when malformed.
std::time_t IsoTime(const char* text) {
  std::tm tm{};
  const char* end = strptime(text, "%Y-%m-%dT%H:%M:%S", &tm);
  return end == nullptr ? -1 : timegm(&tm);
}

void CheckGovernance(const SecurityFiles& f, X509* ca, int domain_id, std::time_t now) {
  tinyxml2::XMLDocument doc;
  auto* rules = Parse(&doc, f.governance, SignedContent(f.governance, f.permissions_ca, ca, now),
                      "domain_access_rules");
  for (auto* r = rules->FirstChildElement("domain_rule"); r != nullptr;
       r = r->NextSiblingElement("domain_rule")) {
    if (DomainsHold(r->FirstChildElement("domains"), domain_id)) return;
  }
  Refuse(f.governance, "no domain_rule covers domain " + std::to_string(domain_id));
}

void CheckPermissions(const SecurityFiles& f, X509* ca, const std::string& subject, int domain_id,
                      std::time_t now) {
  tinyxml2::XMLDocument doc;
  auto* permissions = Parse(&doc, f.permissions,
                            SignedContent(f.permissions, f.permissions_ca, ca, now), "permissions");
  for (auto* g = permissions->FirstChildElement("grant"); g != nullptr;
       g = g->NextSiblingElement("grant")) {
    if (Text(g->FirstChildElement("subject_name")) != subject) continue;
    const std::string grant =
        std::string("grant '") + (g->Attribute("name") ? g->Attribute("name") : "") + "'";
    const auto* validity = g->FirstChildElement("validity");
    const std::time_t from =
        IsoTime(Text(validity ? validity->FirstChildElement("not_before") : nullptr));
    const std::time_t to =
        IsoTime(Text(validity ? validity->FirstChildElement("not_after") : nullptr));
    if (from < 0 || to < 0) Refuse(f.permissions, grant + ": no valid <validity> dates");
    if (now < from)
      Refuse(f.permissions, grant + " is not valid before " +
                                Text(validity->FirstChildElement("not_before")) + " UTC");
    if (now > to)
      Refuse(f.permissions,
             grant + " expired on " + Text(validity->FirstChildElement("not_after")) + " UTC");
    for (auto* r = g->FirstChildElement("allow_rule"); r != nullptr;
         r = r->NextSiblingElement("allow_rule")) {
      if (DomainsHold(r->FirstChildElement("domains"), domain_id)) return;
    }
    Refuse(f.permissions, grant + " allows nothing on domain " + std::to_string(domain_id));
  }
  Refuse(f.permissions,
         "no grant for the certificate's subject '" + subject + "' (" + f.certificate + ")");
}

}  // namespace

SecurityFiles SecurityFilesFor(const std::string& dir, const std::string& identity) {
  const std::filesystem::path root = std::filesystem::absolute(dir);
  const std::filesystem::path id = root / "identities" / identity;
  SecurityFiles f;
  f.identity = identity;
  f.identity_ca = (root / "ca.pem").string();
  f.crl = (root / "crl.pem").string();
  f.permissions_ca = (root / "permissions_ca.pem").string();
  f.governance = (root / "governance.p7s").string();
  f.certificate = (id / "cert.pem").string();
  f.private_key = (id / "key.pem").string();
  f.permissions = (id / "permissions.p7s").string();
  return f;
}

SecuritySummary CheckSecurityFiles(const SecurityFiles& f, int domain_id, std::time_t now) {
  if (!std::filesystem::is_directory(std::filesystem::path(f.certificate).parent_path())) {
    Refuse(std::filesystem::path(f.certificate).parent_path().string(),
           "no such identity directory (make identity '" + f.identity +
               "' with deploy/security_setup.sh, or pick another with --identity)");
  }
  X509Ptr identity_ca = ReadCertificate(f.identity_ca);
  CheckDates(f.identity_ca, identity_ca.get(), now);
  X509Ptr cert = ReadCertificate(f.certificate);
  CheckDates(f.certificate, cert.get(), now);
  // The set-up always makes a revocation list: without it a revoked identity would pass.
  Crl crl = ReadCrl(f.crl, identity_ca.get());
  CheckIssuedBy(f.certificate, cert.get(), f.identity_ca, identity_ca.get(), crl.get(), now);

  const std::string key_text = ReadFile(f.private_key);
  Key key(PEM_read_bio_PrivateKey(MemoryBio(key_text).get(), nullptr, nullptr, nullptr));
  if (!key) Refuse(f.private_key, "not an unencrypted PEM private key (" + OpenSslError() + ")");
  if (X509_check_private_key(cert.get(), key.get()) != 1) {
    ERR_clear_error();
    Refuse(f.private_key, "not the key of " + f.certificate);
  }

  X509Ptr permissions_ca = ReadCertificate(f.permissions_ca);
  CheckDates(f.permissions_ca, permissions_ca.get(), now);
  if (X509_cmp(permissions_ca.get(), identity_ca.get()) == 0 ||
      EVP_PKEY_eq(X509_get0_pubkey(permissions_ca.get()), X509_get0_pubkey(identity_ca.get())) == 1) {
    Refuse(f.permissions_ca, "the permissions authority is the identity CA (" + f.identity_ca +
                                 "): every identity's key could sign permissions; make the "
                                 "credentials anew with deploy/security_setup.sh");
  }
  CheckGovernance(f, permissions_ca.get(), domain_id, now);
  SecuritySummary summary;
  summary.subject = Rfc2253(X509_get_subject_name(cert.get()));
  summary.not_after = Print(X509_get0_notAfter(cert.get()));
  CheckPermissions(f, permissions_ca.get(), summary.subject, domain_id, now);
  return summary;
}

std::vector<std::pair<std::string, std::string>> SecurityProperties(const SecurityFiles& f) {
  const std::string pki = "dds.sec.auth.builtin.PKI-DH.";
  const std::string access = "dds.sec.access.builtin.Access-Permissions.";
  std::vector<std::pair<std::string, std::string>> properties = {
      {"dds.sec.auth.plugin", "builtin.PKI-DH"},
      {pki + "identity_ca", "file://" + f.identity_ca},
      {pki + "identity_certificate", "file://" + f.certificate},
      {pki + "private_key", "file://" + f.private_key},
      {"dds.sec.access.plugin", "builtin.Access-Permissions"},
      {access + "permissions_ca", "file://" + f.permissions_ca},
      {access + "governance", "file://" + f.governance},
      {access + "permissions", "file://" + f.permissions},
      {"dds.sec.crypto.plugin", "builtin.AES-GCM-GMAC"},
  };
  // Peers (and this participant) whose certificate the CRL lists fail authentication.
  properties.emplace_back(pki + "identity_crl", "file://" + f.crl);
  return properties;
}

}  // namespace harrier::services
