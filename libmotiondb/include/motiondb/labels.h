// Gesture labels for imported takes, from one of two sources: a CSV file of `file,gesture` rows, or
// a regular expression whose one capture group, applied to the file name, is the label (e.g.
// `^dataset-\d+_(.+?)_[^_]+_\d+\.bvh$` turns `dataset-2_wave-left-hand_normal_001.bvh` into
// `wave-left-hand`). The import pipeline (import.h) uses them to fill take.gesture.
//
// CSV format: one row per line, two fields separated by a comma. A field may be quoted with `"`
// (then it may hold commas; `""` is a literal quote; it may not span lines). Spaces and tabs
// around fields are trimmed. Blank lines and lines whose first non-blank character is `#` are
// ignored. The first row may be the header `file,gesture` (any case; `label` for `gesture` too). A
// UTF-8 byte order mark and CRLF line ends are accepted. Errors name "source:line".
#ifndef MOTIONDB_LABELS_H_
#define MOTIONDB_LABELS_H_

#include <cstddef>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "motiondb/error.h"

namespace motiondb {

struct LabelRow {
  std::string file;     // a file name (`walk_01.bvh`) or a path relative to the CSV's folder
  std::string gesture;  // never empty
  long line = 0;        // 1-based line in the CSV
};

struct LabelTable {
  std::string source;              // the name errors and warnings use
  std::filesystem::path base_dir;  // relative paths in `file` are relative to this folder
  std::vector<LabelRow> rows;      // in file order; no file appears twice

  // Index of the row labelling `input`: the row whose `file` equals input's file name, or, when
  // `file` contains a '/', names the same file as input relative to base_dir. None if no row does.
  std::optional<std::size_t> find(const std::filesystem::path& input) const;
};

// Fails (kInvalidInput, "source:line: what") on a row without exactly two fields, an empty file or
// gesture, a broken quote, a control character, a file listed twice, or a file with no rows.
Result<LabelTable> parse_label_csv(std::string_view text, std::string_view source_name);
// Reads the file (its path is the source name; base_dir = its folder) and parses it.
Result<LabelTable> read_label_csv(const std::filesystem::path& path);

// A compiled --label-pattern (ECMAScript syntax, std::regex). Cheap to copy.
class LabelPattern {
 public:
  // Fails (kInvalidInput) on a malformed pattern or one without exactly one capture group.
  static Result<LabelPattern> compile(std::string_view pattern);

  // The label of a file name: the capture group of the first match (std::regex_search), or none
  // if the name does not match or the group captures nothing.
  Result<std::optional<std::string>> match(std::string_view file_name) const;
  const std::string& pattern() const { return pattern_; }

 private:
  struct Impl;
  LabelPattern(std::string pattern, std::shared_ptr<const Impl> impl);
  std::string pattern_;
  std::shared_ptr<const Impl> impl_;
};

}  // namespace motiondb

#endif  // MOTIONDB_LABELS_H_
