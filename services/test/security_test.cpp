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

std::string Run(const std::string& command) {
  const int rc = std::system((command + " > /dev/null").c_str());
  return rc == 0 ? "" : "failed (" + std::to_string(rc) + "): " + command;
}

std::string MakeCredentials(const fs::path& dir, const std::string& args) {
  return Run(std::string(HARRIER_DEPLOY_DIR) + "/security_setup.sh " + dir.string() + " " + args);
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
  ASSERT_FALSE(f.crl.empty());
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
      why.find(f.permissions + ": signature not made by the permissions CA " + f.permissions_ca),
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
  EXPECT_NE(why.find(f.permissions + ": signature not made by the permissions CA"),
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
  }
  EXPECT_EQ(plugins, 3);
}

}  // namespace
}  // namespace harrier::services
