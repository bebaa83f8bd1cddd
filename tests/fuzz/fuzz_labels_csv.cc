// libFuzzer target: parse_label_csv must accept or refuse any bytes without crashing, hanging or
// leaking. A table that parses must keep labels.h's promises: at least one row, no empty file or
// gesture, no control characters, no file twice, rows in line order. Seeds:
// tests/fuzz/corpus/labels_csv, tests/bad_input/csv.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <set>
#include <string>
#include <string_view>

#include "motiondb/labels.h"

namespace {

[[noreturn]] void fail(const char* what) {
  std::fprintf(stderr, "fuzz_labels_csv: %s\n", what);
  std::abort();
}

bool has_control(const std::string& text) {
  for (unsigned char c : text) {
    if (c < 0x20 || c == 0x7f) return true;
  }
  return false;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  motiondb::Result<motiondb::LabelTable> table = motiondb::parse_label_csv(text, "fuzz.csv");
  if (!table.ok()) {
    if (table.error().where().rfind("fuzz.csv", 0) != 0) fail("error does not name the source");
    return 0;
  }
  const motiondb::LabelTable& labels = table.value();
  if (labels.rows.empty()) fail("a table without rows");
  std::set<std::string> files;
  long previous_line = 0;
  for (const motiondb::LabelRow& row : labels.rows) {
    if (row.file.empty() || row.gesture.empty()) fail("an empty field");
    if (has_control(row.file) || has_control(row.gesture)) fail("a control character");
    if (!files.insert(row.file).second) fail("a file listed twice");
    if (row.line <= previous_line) fail("rows out of line order");
    previous_line = row.line;
  }
  return 0;
}
