#pragma once
// DDS Security (OMG DDS Security 1.1, Fast DDS's builtin plugins) for a participant: the
// credentials of one identity in a directory made by deploy/security_setup.sh, checked
// before the participant is created.
//
// Why check what Fast DDS checks again: Fast DDS 2.9.1 refuses a bad credential with
// "Cannot create participant due to initialization error" and no reason (its permissions
// exceptions are not logged); a user needs the file and what is wrong with it.
#include <ctime>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace harrier::services {

/// A credential that cannot be used; what() names the file and the reason. An
/// invalid_argument, so a process refuses it at start-up as a bad configuration (exit 2).
class SecurityError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

/// The files of one identity in a security directory DIR:
///   DIR/ca.pem                                  the identity CA
///   DIR/crl.pem                                 its revocation list
///   DIR/permissions_ca.pem                      the permissions authority (issues no identity)
///   DIR/governance.p7s                          the domain's rules, signed by the authority
///   DIR/identities/NAME/{cert.pem,key.pem,permissions.p7s}
struct SecurityFiles {
  std::string identity;  // NAME
  std::string identity_ca;
  std::string crl;
  std::string permissions_ca;
  std::string governance;
  std::string certificate;
  std::string private_key;
  std::string permissions;
};

/// The files of `identity` under `dir` (made absolute); nothing is read.
SecurityFiles SecurityFilesFor(const std::string& dir, const std::string& identity);

/// What a check found, for the start-up log.
struct SecuritySummary {
  std::string subject;    // the certificate's subject, RFC 2253 (as in the grant)
  std::string not_after;  // the certificate's end of validity
};

/// Everything Fast DDS will need for `domain_id` at `now`, in the order it would fail:
/// every file readable, the revocation list included; the certificate parses, is within its
/// validity and was signed by the identity CA and not revoked by the CRL; the key is the
/// certificate's; the permissions authority is not the identity CA; governance and
/// permissions carry a valid S/MIME signature made by the permissions authority's own
/// certificate (a signer that merely chains to a CA, an identity's key, is refused); the
/// governance has a rule for the domain; the permissions have a grant for the certificate's
/// subject, valid at `now`, with a rule for the domain. Throws SecurityError naming the file
/// and the reason.
SecuritySummary CheckSecurityFiles(const SecurityFiles& files, int domain_id,
                                   std::time_t now = std::time(nullptr));

/// The participant properties that turn on authentication (PKI-DH), access control
/// (Access-Permissions) and encryption (AES-GCM-GMAC) with `files`.
std::vector<std::pair<std::string, std::string>> SecurityProperties(const SecurityFiles& files);

}  // namespace harrier::services
