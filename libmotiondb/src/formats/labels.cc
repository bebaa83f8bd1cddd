#include "motiondb/labels.h"

#include <cctype>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>
#include <system_error>

namespace motiondb {
namespace {

namespace fs = std::filesystem;

bool is_blank(char c) { return c == ' ' || c == '\t'; }

std::string_view trim(std::string_view text) {
  while (!text.empty() && is_blank(text.front())) text.remove_prefix(1);
  while (!text.empty() && is_blank(text.back())) text.remove_suffix(1);
  return text;
}

std::string lower(std::string_view text) {
  std::string out(text);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

// Splits one CSV line into fields; `error` receives a message on failure.
std::optional<std::vector<std::string>> split_fields(std::string_view line, std::string* error) {
  std::vector<std::string> fields;
  std::size_t i = 0;
  for (;;) {
    while (i < line.size() && is_blank(line[i])) ++i;
    std::string field;
    if (i < line.size() && line[i] == '"') {
      const std::size_t opened = i + 1;
      ++i;
      bool closed = false;
      while (i < line.size()) {
        if (line[i] == '"') {
          if (i + 1 < line.size() && line[i + 1] == '"') {
            field.push_back('"');
            i += 2;
            continue;
          }
          closed = true;
          ++i;
          break;
        }
        field.push_back(line[i++]);
      }
      if (!closed) {
        *error = "quoted field " + std::to_string(fields.size() + 1) + " opened at column " +
                 std::to_string(opened) + " is not closed on this line";
        return std::nullopt;
      }
      while (i < line.size() && is_blank(line[i])) ++i;
      if (i < line.size() && line[i] != ',') {
        *error = std::string("unexpected '") + line[i] + "' after the closing quote of field " +
                 std::to_string(fields.size() + 1);
        return std::nullopt;
      }
    } else {
      const std::size_t start = i;
      while (i < line.size() && line[i] != ',') ++i;
      const std::string_view raw = trim(line.substr(start, i - start));
      if (raw.find('"') != std::string_view::npos) {
        *error = "a quote inside unquoted field " + std::to_string(fields.size() + 1) +
                 "; quote the whole field and double the quote (\"a\"\"b\")";
        return std::nullopt;
      }
      field = std::string(raw);
    }
    for (unsigned char c : field) {
      if (c < 0x20 || c == 0x7f) {
        char code[8];
        std::snprintf(code, sizeof(code), "0x%02x", c);
        *error = std::string("control character ") + code + " in field " +
                 std::to_string(fields.size() + 1);
        return std::nullopt;
      }
    }
    fields.push_back(std::move(field));
    if (i >= line.size()) break;
    ++i;  // the comma
  }
  return fields;
}

}  // namespace

Result<LabelTable> parse_label_csv(std::string_view text, std::string_view source_name) {
  LabelTable table;
  table.source = std::string(source_name);
  if (text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);
  std::map<std::string, long> first_line;
  bool seen_row = false;
  long line_number = 0;
  std::size_t at = 0;
  while (at < text.size()) {
    ++line_number;
    std::size_t end = text.find('\n', at);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(at, end - at);
    at = end + 1;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    const std::string_view content = trim(line);
    if (content.empty() || content.front() == '#') continue;
    const std::string where = at_line(source_name, line_number);

    std::string error;
    const std::optional<std::vector<std::string>> fields = split_fields(line, &error);
    if (!fields.has_value()) return Error(ErrorCode::kInvalidInput, where, error);
    if (fields->size() != 2) {
      return Error(ErrorCode::kInvalidInput, where,
                   "expected 2 fields (file,gesture), found " + std::to_string(fields->size()));
    }
    const std::string& file = (*fields)[0];
    const std::string& gesture = (*fields)[1];
    if (!seen_row) {
      seen_row = true;
      const std::string second = lower(gesture);
      if (lower(file) == "file" && (second == "gesture" || second == "label")) continue;
    }
    if (file.empty()) return Error(ErrorCode::kInvalidInput, where, "empty file name");
    if (gesture.empty()) {
      return Error(ErrorCode::kInvalidInput, where,
                   "empty gesture for '" + file +
                       "' (leave the file out of the CSV to import it unlabelled)");
    }
    const auto [previous, inserted] = first_line.emplace(file, line_number);
    if (!inserted) {
      return Error(ErrorCode::kInvalidInput, where,
                   "'" + file + "' is labelled twice (first at " +
                       at_line(source_name, previous->second) + ")");
    }
    table.rows.push_back({file, gesture, line_number});
  }
  if (table.rows.empty()) {
    return Error(ErrorCode::kInvalidInput, std::string(source_name),
                 "no label rows (expected lines of file,gesture)");
  }
  return table;
}

Result<LabelTable> read_label_csv(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    std::error_code ec;
    const bool exists = fs::exists(path, ec);
    return Error(exists ? ErrorCode::kIoError : ErrorCode::kNotFound, path.string(),
                 exists ? "cannot read the label file" : "no such label file");
  }
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) return Error(ErrorCode::kIoError, path.string(), "read failed");
  MOTIONDB_TRY(LabelTable table, parse_label_csv(text.str(), path.string()));
  table.base_dir = path.parent_path();
  return table;
}

std::optional<std::size_t> LabelTable::find(const std::filesystem::path& input) const {
  const std::string name = input.filename().string();
  std::error_code ec;
  std::optional<fs::path> input_full;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const std::string& file = rows[i].file;
    if (file.find('/') == std::string::npos) {
      if (file == name) return i;
      continue;
    }
    if (!input_full.has_value()) input_full = fs::weakly_canonical(fs::absolute(input, ec), ec);
    const fs::path candidate = fs::weakly_canonical(fs::absolute(base_dir / file, ec), ec);
    if (!ec && candidate == *input_full) return i;
  }
  return std::nullopt;
}

struct LabelPattern::Impl {
  std::regex regex;
};

LabelPattern::LabelPattern(std::string pattern, std::shared_ptr<const Impl> impl)
    : pattern_(std::move(pattern)), impl_(std::move(impl)) {}

Result<LabelPattern> LabelPattern::compile(std::string_view pattern) {
  const std::string where = "--label-pattern '" + std::string(pattern) + "'";
  try {
    auto impl = std::make_shared<Impl>();
    impl->regex = std::regex(pattern.begin(), pattern.end(), std::regex::ECMAScript);
    const unsigned groups = impl->regex.mark_count();
    if (groups != 1) {
      return Error(ErrorCode::kInvalidInput, where,
                   "needs exactly one capture group (the label), found " + std::to_string(groups));
    }
    return LabelPattern(std::string(pattern), std::move(impl));
  } catch (const std::regex_error& e) {
    return Error(ErrorCode::kInvalidInput, where, std::string("malformed pattern: ") + e.what());
  } catch (const std::bad_alloc&) {
    return Error(ErrorCode::kLimitExceeded, where, "out of memory compiling the pattern");
  }
}

Result<std::optional<std::string>> LabelPattern::match(std::string_view file_name) const {
  try {
    std::match_results<std::string_view::const_iterator> match;
    if (!std::regex_search(file_name.begin(), file_name.end(), match, impl_->regex) ||
        !match[1].matched || match[1].length() == 0) {
      return std::optional<std::string>();
    }
    return std::optional<std::string>(match[1].str());
  } catch (const std::regex_error& e) {
    return Error(ErrorCode::kLimitExceeded, "--label-pattern '" + pattern_ + "'",
                 "matching '" + std::string(file_name) + "' failed: " + e.what());
  }
}

}  // namespace motiondb
