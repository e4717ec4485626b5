// docs/configuration.md and the code agree: every key the loader accepts is documented, every
// documented key is accepted, and the documented example loads.
#include <gtest/gtest.h>

#include <regex>
#include <set>

#include <splatcast/core/file.h>
#include <splatcast/test/support.h>

#include "config.h"

namespace splatcast::server {
namespace {

std::string Docs() {
  auto text = core::ReadFileText(test::SourceDir() / "docs" / "configuration.md");
  EXPECT_TRUE(text) << text.error().ToString();
  return text ? *text : "";
}

TEST(ConfigDocs, EveryKeyIsDocumentedAndEveryDocumentedKeyExists) {
  std::string docs = Docs();
  std::set<std::string> documented;
  std::regex row(R"(\n\| `([a-z_.\[\]]+)` \|)");
  for (auto it = std::sregex_iterator(docs.begin(), docs.end(), row); it != std::sregex_iterator(); ++it) {
    documented.insert((*it)[1]);
  }
  std::set<std::string> code;
  for (const auto& k : ConfigKeys()) code.insert(std::string(k.key));
  for (const auto& k : code) EXPECT_TRUE(documented.count(k)) << "undocumented key " << k;
  for (const auto& k : documented) EXPECT_TRUE(code.count(k)) << "documented key the code lacks: " << k;
  EXPECT_GT(code.size(), 40u);
}

TEST(ConfigDocs, DocumentedDefaultsAreTheCodeDefaults) {
  std::string docs = Docs();
  ServerConfig defaults;
  // Scalar keys: applying the documented default must leave the default config unchanged.
  for (const auto& k : ConfigKeys()) {
    if (k.key.find('[') != std::string::npos) continue;
    std::string def(k.default_value);
    if (def == "\"\"") def = "";
    ServerConfig c;
    ASSERT_TRUE(ApplyOverride(&c, std::string(k.key) + "=" + def)) << k.key;
    EXPECT_TRUE(c == defaults) << k.key << ": the documented default is not the default in the code";
    EXPECT_NE(docs.find("| `" + std::string(k.key) + "` | " + std::string(k.type) + " | `" +
                        std::string(k.default_value) + "` |"),
              std::string::npos)
        << k.key << ": docs row out of date";
  }
}

TEST(ConfigDocs, TheDocumentedExampleLoads) {
  std::string docs = Docs();
  auto start = docs.find("```yaml\n");
  ASSERT_NE(start, std::string::npos);
  auto end = docs.find("```", start + 8);
  auto cfg = ParseConfig(docs.substr(start + 8, end - start - 8), "configuration.md example");
  ASSERT_TRUE(cfg) << cfg.error().ToString();
  ASSERT_TRUE(cfg->Validate()) << cfg->Validate().error().ToString();
  EXPECT_EQ(cfg->rooms.size(), 1u);
  EXPECT_EQ(cfg->rooms[0].avatars.size(), 2u);
  EXPECT_EQ(cfg->listeners.size(), 2u);
  EXPECT_EQ(cfg->listeners[1].senders[0].avatar, "bob");
  EXPECT_TRUE(cfg->smoothing);
}

TEST(Config, AvatarBackgroundAndAdvertiseHost) {
  auto ok = ParseConfig(
      "server:\n  advertise_host: studio.local\nrooms:\n  - id: r\n    avatars:\n      - id: a\n"
      "        background: \"#00ff00\"\n",
      "x.yaml");
  ASSERT_TRUE(ok) << ok.error().ToString();
  EXPECT_TRUE(ok->Validate());
  EXPECT_EQ(ok->advertise_host, "studio.local");
  EXPECT_EQ(ok->rooms[0].avatars[0].background, "#00ff00");
  auto rgb = ParseHexColour("#00ff80");
  ASSERT_TRUE(rgb);
  EXPECT_FLOAT_EQ((*rgb)[1], 1.f);
  EXPECT_NEAR((*rgb)[2], 128.f / 255.f, 1e-6);
  EXPECT_FALSE(ParseHexColour("green"));
  EXPECT_FALSE(ParseHexColour("#0f0"));
  auto bad = ParseConfig("rooms:\n  - id: r\n    avatars:\n      - id: a\n        background: green\n", "x.yaml");
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("background"), std::string::npos) << bad.error().message;
  ServerConfig c;
  c.advertise_host = "bad host/";
  EXPECT_FALSE(c.Validate());
}

TEST(Config, UnknownKeysAndBadValuesNameTheKey) {
  auto a = ParseConfig("server:\n  prot: 80\n", "x.yaml");
  ASSERT_FALSE(a);
  EXPECT_NE(a.error().message.find("server.prot"), std::string::npos) << a.error().message;
  auto b = ParseConfig("render:\n  fps: fast\n", "x.yaml");
  ASSERT_FALSE(b);
  EXPECT_NE(b.error().message.find("render.fps"), std::string::npos) << b.error().message;
  auto c = ParseConfig("rooms:\n  - id: r\n    avatars:\n      - id: a\n        colour: red\n", "x.yaml");
  ASSERT_FALSE(c);
  EXPECT_NE(c.error().message.find("colour"), std::string::npos);
  auto d = ParseConfig("rooms: [", "x.yaml");
  ASSERT_FALSE(d);
  auto e = ParseConfig("rooms:\n  - id: r\n    avatars:\n      - id: a\n      - id: a\n", "x.yaml");
  ASSERT_TRUE(e);
  EXPECT_FALSE(e->Validate());
  ServerConfig f;
  EXPECT_FALSE(ApplyOverride(&f, "render.fps"));
  EXPECT_FALSE(ApplyOverride(&f, "nope=1"));
  EXPECT_TRUE(ApplyOverride(&f, "render.fps=60"));
  EXPECT_EQ(f.fps, 60);
}

}  // namespace
}  // namespace splatcast::server
