// The credential checks a secure process runs before it joins a domain, on credentials
// made by deploy/security_setup.sh.
#include "harrier/services/security.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace harrier::services {
namespace {

namespace fs = std::filesystem;

std::string Shell(const std::string& command) {
  const int rc = std::system((command + " > /dev/null").c_str());
  return rc == 0 ? "" : "failed (" + std::to_string(rc) + "): " + command;
}

std::string MakeCredentials(const fs::path& dir, const std::string& args) {
  return Shell(std::string(HARRIER_DEPLOY_DIR) + "/security_setup.sh " + dir.string() + " " + args);
}

std::string ReadText(const fs::path& path) {
  std::ifstream in(path);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

// The SecurityError message of a check, or "" when it passed.
std::string Refusal(const SecurityFiles& files, int domain) {
  try {
    CheckSecurityFiles(files, domain);
  } catch (const SecurityError& e) {
    return e.what();
  }
  return "";
}

class SecurityFilesTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = fs::temp_directory_path() / ("harrier_security_test_" + std::to_string(getpid()));
    fs::remove_all(root_);
    // Two deployments with CAs of their own, and an identity whose certificate expired.
    ASSERT_EQ(MakeCredentials(root_ / "a", "tracker=tracker console=console replayer=replayer"),
              "");
    ASSERT_EQ(MakeCredentials(root_ / "b", "tracker=tracker"), "");
    ASSERT_EQ(
        MakeCredentials(root_ / "a", "--start 20200101000000Z --end 20210101000000Z old=tracker"),
        "");
    ASSERT_EQ(MakeCredentials(root_ / "a", "lost=tracker"), "");
    ASSERT_EQ(MakeCredentials(root_ / "a", "--revoke lost"), "");
  }
  static void TearDownTestSuite() { fs::remove_all(root_); }

  static SecurityFiles Files(const std::string& deployment, const std::string& identity) {
    return SecurityFilesFor((root_ / deployment).string(), identity);
  }
  // A copy of deployment a in which `edit` changed something.
  static SecurityFiles Tampered(const std::string& identity, void (*edit)(const fs::path&)) {
    const fs::path copy = root_ / "tampered";
    fs::remove_all(copy);
    fs::copy(root_ / "a", copy, fs::copy_options::recursive);
    edit(copy);
    return SecurityFilesFor(copy.string(), identity);
  }

  static fs::path root_;
};
fs::path SecurityFilesTest::root_;

TEST_F(SecurityFilesTest, AcceptsTheIdentitiesTheSetupMade) {
  EXPECT_EQ(Refusal(Files("a", "tracker"), 7), "");
  EXPECT_EQ(Refusal(Files("b", "tracker"), 229), "");
  const SecuritySummary s = CheckSecurityFiles(Files("a", "tracker"), 7);
  // The grant's subject as Fast DDS compares it: RFC 2253 order, no spaces.
  EXPECT_EQ(s.subject, "CN=tracker,O=Harrier,C=US");
  EXPECT_NE(ReadText(root_ / "a/identities/tracker/permissions.xml").find(s.subject),
            std::string::npos);
}

TEST_F(SecurityFilesTest, RefusesAMissingIdentityNamingTheDirectory) {
  const std::string why = Refusal(Files("a", "planner_c"), 7);
  EXPECT_NE(why.find((root_ / "a/identities/planner_c").string()), std::string::npos) << why;
  EXPECT_NE(why.find("no such identity"), std::string::npos) << why;
}

TEST_F(SecurityFilesTest, RefusesAnExpiredCertificate) {
  const std::string why = Refusal(Files("a", "old"), 7);
  EXPECT_NE(why.find((root_ / "a/identities/old/cert.pem").string()), std::string::npos) << why;
  EXPECT_NE(why.find("certificate expired on Jan  1 00:00:00 2021 GMT"), std::string::npos) << why;
}

TEST_F(SecurityFilesTest, RefusesARevokedCertificate) {
  const SecurityFiles f = Files("a", "lost");
  const std::string why = Refusal(f, 7);
  EXPECT_NE(why.find(f.certificate + ": certificate not accepted by the identity CA " +
                     f.identity_ca + " (certificate revoked)"),
            std::string::npos)
      << why;
  bool passed_to_fast_dds = false;
  for (const auto& [name, value] : SecurityProperties(f)) {
    passed_to_fast_dds |=
        name == "dds.sec.auth.builtin.PKI-DH.identity_crl" && value == "file://" + f.crl;
  }
  EXPECT_TRUE(passed_to_fast_dds);
}

TEST_F(SecurityFilesTest, RefusesARevocationListOfAnotherCa) {
  const SecurityFiles f = Tampered("tracker", [](const fs::path& copy) {
    fs::copy_file(root_ / "b/crl.pem", copy / "crl.pem", fs::copy_options::overwrite_existing);
  });
  const std::string why = Refusal(f, 7);
  EXPECT_NE(why.find(f.crl + ": revocation list not signed by the identity CA"), std::string::npos)
      << why;
}

TEST_F(SecurityFilesTest, RefusesPermissionsSignedByAnotherCa) {
  const SecurityFiles f = Tampered("tracker", [](const fs::path& copy) {
    fs::copy_file(root_ / "b/identities/tracker/permissions.p7s",
                  copy / "identities/tracker/permissions.p7s",
                  fs::copy_options::overwrite_existing);
  });
  const std::string why = Refusal(f, 7);
  EXPECT_NE(
      why.find(f.permissions + ": signature not made by the permissions authority " + f.permissions_ca),
      std::string::npos)
      << why;
}

TEST_F(SecurityFilesTest, RefusesACertificateOfAnotherCa) {
  const SecurityFiles f = Tampered("tracker", [](const fs::path& copy) {
    for (const char* file : {"cert.pem", "key.pem"}) {
      fs::copy_file(root_ / "b/identities/tracker" / file, copy / "identities/tracker" / file,
                    fs::copy_options::overwrite_existing);
    }
  });
  const std::string why = Refusal(f, 7);
  EXPECT_NE(why.find(f.certificate + ": certificate not accepted by the identity CA"),
            std::string::npos)
      << why;
}

TEST_F(SecurityFilesTest, RefusesAKeyThatIsNotTheCertificates) {
  const SecurityFiles f = Tampered("tracker", [](const fs::path& copy) {
    fs::copy_file(copy / "identities/console/key.pem", copy / "identities/tracker/key.pem",
                  fs::copy_options::overwrite_existing);
  });
  const std::string why = Refusal(f, 7);
  EXPECT_NE(why.find(f.private_key + ": not the key of " + f.certificate), std::string::npos)
      << why;
}

TEST_F(SecurityFilesTest, RefusesAnEditedPermissionsDocument) {
  // One more topic written into the signed text: the signature no longer holds.
  const SecurityFiles f = Tampered("tracker", [](const fs::path& copy) {
    const fs::path p7s = copy / "identities/tracker/permissions.p7s";
    std::string text = ReadText(p7s);
    const std::string grant = "<topic>harrier/command</topic>";
    text.replace(text.find(grant), grant.size(), "<topic>harrier/*</topic>      ");
    std::ofstream(p7s) << text;
  });
  const std::string why = Refusal(f, 7);
  EXPECT_NE(why.find(f.permissions + ": signature not made by the permissions authority"),
            std::string::npos)
      << why;
}

TEST_F(SecurityFilesTest, RefusesAGrantForAnotherSubject) {
  // A validly signed document, but the tracker's grant given to the console.
  const SecurityFiles f = Tampered("console", [](const fs::path& copy) {
    fs::copy_file(copy / "identities/tracker/permissions.p7s",
                  copy / "identities/console/permissions.p7s",
                  fs::copy_options::overwrite_existing);
  });
  const std::string why = Refusal(f, 7);
  EXPECT_NE(why.find(f.permissions +
                     ": no grant for the certificate's subject 'CN=console,O=Harrier,C=US'"),
            std::string::npos)
      << why;
}

TEST_F(SecurityFilesTest, RefusesADomainOutsideTheGrant) {
  // The replayer publishes into the replay domains (230-232) only.
  EXPECT_EQ(Refusal(Files("a", "replayer"), 231), "");
  const std::string why = Refusal(Files("a", "replayer"), 7);
  EXPECT_NE(why.find("grant 'replayer' allows nothing on domain 7"), std::string::npos) << why;
  // The flight roles stay out of the replay domains.
  EXPECT_NE(Refusal(Files("a", "tracker"), 231).find("allows nothing on domain 231"),
            std::string::npos);
}

// `who`'s document `xml` (with one more grant written in) signed with `who`'s own
// certificate and key, as an identity holder could.
void SignWithOwnKey(const fs::path& copy, const std::string& who, const std::string& xml,
                    const std::string& p7s) {
  const fs::path id = copy / "identities" / who;
  std::string text = ReadText(copy / xml);
  const std::string deny = "<default>DENY</default>";
  if (text.find(deny) != std::string::npos) {
    text.replace(text.find(deny), deny.size(), "<default>ALLOW</default>");
  }
  std::ofstream(copy / "forged.xml") << text;
  ASSERT_EQ(Shell("openssl smime -sign -text -in " + (copy / "forged.xml").string() + " -out " +
                (copy / p7s).string() + " -signer " + (id / "cert.pem").string() + " -inkey " +
                (id / "key.pem").string()),
            "");
}

TEST_F(SecurityFilesTest, RefusesPermissionsAnIdentitySignedWithItsOwnKey) {
  // The identity chains to the identity CA; the permissions authority is another one
  const SecurityFiles f = Tampered("tracker", [](const fs::path& copy) {
    SignWithOwnKey(copy, "tracker", "identities/tracker/permissions.xml",
                   "identities/tracker/permissions.p7s");
  });
  const std::string why = Refusal(f, 7);
  EXPECT_NE(why.find(f.permissions + ": signature not made by the permissions authority"),
            std::string::npos)
      << why;
}

TEST_F(SecurityFilesTest, RefusesAGovernanceAnIdentitySignedWithItsOwnKey) {
  const SecurityFiles f = Tampered("tracker", [](const fs::path& copy) {
    SignWithOwnKey(copy, "console", "governance.xml", "governance.p7s");
  });
  const std::string why = Refusal(f, 7);
  EXPECT_NE(why.find(f.governance + ": signature not made by the permissions authority"),
            std::string::npos)
      << why;
}

TEST_F(SecurityFilesTest, RefusesDocumentsTheIdentityCaSigned) {
  // As the set-up used to sign them: the identity CA is no permissions authority
  const SecurityFiles f = Tampered("tracker", [](const fs::path& copy) {
    ASSERT_EQ(Shell("openssl smime -sign -text -in " + (copy / "identities/tracker/permissions.xml").string() +
                  " -out " + (copy / "identities/tracker/permissions.p7s").string() + " -signer " +
                  (copy / "ca.pem").string() + " -inkey " + (copy / "private/ca.key").string()),
              "");
  });
  const std::string why = Refusal(f, 7);
  EXPECT_NE(why.find(f.permissions + ": signature not made by the permissions authority"),
            std::string::npos)
      << why;
}

TEST_F(SecurityFilesTest, RefusesAPermissionsAuthorityThatIsTheIdentityCa) {
  const SecurityFiles f = Tampered("tracker", [](const fs::path& copy) {
    fs::copy_file(copy / "ca.pem", copy / "permissions_ca.pem", fs::copy_options::overwrite_existing);
  });
  const std::string why = Refusal(f, 7);
  EXPECT_NE(why.find(f.permissions_ca + ": the permissions authority is the identity CA"),
            std::string::npos)
      << why;
}

TEST_F(SecurityFilesTest, RefusesADeletedRevocationList) {
  // A revoked identity whose crl.pem went missing must not pass for a valid one
  const SecurityFiles f = Tampered("lost", [](const fs::path& copy) { fs::remove(copy / "crl.pem"); });
  const std::string why = Refusal(f, 7);
  EXPECT_NE(why.find(f.crl + ": cannot read"), std::string::npos) << why;
}

TEST_F(SecurityFilesTest, ANewPermissionsAuthoritySignsTheKeptIdentitiesAnew) {
  // Credentials made before there was a permissions authority: adding one identity makes
  // it, and the identities already there are accepted again
  const fs::path old = root_ / "old_layout";
  fs::remove_all(old);
  fs::copy(root_ / "a", old, fs::copy_options::recursive);
  fs::remove(old / "permissions_ca.pem");
  fs::remove(old / "private/permissions_ca.key");
  ASSERT_EQ(MakeCredentials(old, "extra=console"), "");
  EXPECT_EQ(Refusal(SecurityFilesFor(old.string(), "tracker"), 7), "");
  EXPECT_EQ(Refusal(SecurityFilesFor(old.string(), "extra"), 7), "");
  EXPECT_NE(ReadText(old / "permissions_ca.pem"), ReadText(root_ / "a/permissions_ca.pem"));
}

TEST_F(SecurityFilesTest, RefusesAnUnreadableFile) {
  const SecurityFiles f =
      Tampered("tracker", [](const fs::path& copy) { fs::remove(copy / "governance.p7s"); });
  const std::string why = Refusal(f, 7);
  EXPECT_NE(why.find(f.governance + ": cannot read (No such file or directory)"), std::string::npos)
      << why;
}

TEST(SecurityPropertiesTest, NamesTheBuiltinPluginsAndFiles) {
  const SecurityFiles f = SecurityFilesFor("/etc/harrier/security", "tracker");
  EXPECT_EQ(f.certificate, "/etc/harrier/security/identities/tracker/cert.pem");
  int plugins = 0;
  for (const auto& [name, value] : SecurityProperties(f)) {
    if (name == "dds.sec.auth.plugin") plugins += value == "builtin.PKI-DH";
    if (name == "dds.sec.access.plugin") plugins += value == "builtin.Access-Permissions";
    if (name == "dds.sec.crypto.plugin") plugins += value == "builtin.AES-GCM-GMAC";
    if (name == "dds.sec.access.builtin.Access-Permissions.permissions") {
      EXPECT_EQ(value, "file://" + f.permissions);
    }
    // Peers check governance and permissions against the authority, not the identity CA.
    if (name == "dds.sec.access.builtin.Access-Permissions.permissions_ca") {
      EXPECT_EQ(value, "file:///etc/harrier/security/permissions_ca.pem");
    }
  }
  EXPECT_EQ(plugins, 3);
}

}  // namespace
}  // namespace harrier::services
