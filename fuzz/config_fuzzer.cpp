// splatcastd's YAML configuration (yaml-cpp) and its key=value command-line overrides.
#include <string>
#include <string_view>

#include "config.h"
#include "fuzz_util.h"

using namespace splatcast;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::string_view text(reinterpret_cast<const char*>(data), size);
  auto config = server::ParseConfig(text, "fuzz.yaml");
  if (config) {
    (void)config->Validate();
    (void)server::Describe(*config);
  } else {
    FUZZ_ASSERT(!config.error().message.empty());
  }
  // Each line as an override ("render.fps=60"), as `splatcastd --set` passes them.
  server::ServerConfig base = server::DemoConfig();
  size_t start = 0;
  for (int line = 0; line < 16 && start < text.size(); ++line) {
    size_t end = text.find('\n', start);
    if (end == std::string_view::npos) end = text.size();
    (void)server::ApplyOverride(&base, text.substr(start, end - start));
    start = end + 1;
  }
  return 0;
}
