// BVH reader: parse_bvh (text) and read_bvh (a file, through read_file).
#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <exception>
#include <new>
#include <string>
#include <unordered_set>
#include <utility>
#include <vector>

#include "bvh_lexer.h"
#include "motiondb/bvh.h"
#include "motiondb/file_io.h"

namespace motiondb {
namespace {

using namespace bvh_lexer;  // NOLINT(build/namespaces): the reader's own vocabulary

// ---------------------------------------------------------------------------------------------
// Parser

class BvhParser {
 public:
  BvhParser(std::string_view text, std::string_view source, const BvhLimits& limits)
      : text_(text), source_(source), limits_(limits), scan_(text) {}

  Result<Motion> parse() {
    MOTIONDB_TRY_STATUS(check_line_lengths());
    MOTIONDB_TRY_STATUS(parse_hierarchy());
    Skeleton& skeleton = motion_.skeleton;
    skeleton.metres_per_unit = guess_metres_per_unit(rest_pose_size(skeleton));
    MOTIONDB_TRY_STATUS(parse_motion_header());
    MOTIONDB_TRY_STATUS(parse_frames());
    MOTIONDB_TRY_STATUS(skeleton.validate(source_));
    return std::move(motion_);
  }

 private:
  struct OpenBlock {
    int joint;
    long open_line;
    bool has_offset = false;
    bool has_channels = false;
    bool has_children = false;
  };

  Error fail(long line, std::string what, ErrorCode code = ErrorCode::kInvalidInput) const {
    return Error(code, at_line(source_, line), std::move(what));
  }

  std::string joint_label(int index) const {
    const Joint& joint = motion_.skeleton.joints[index];
    if (!joint.end_site) return "joint " + shown(joint.name);
    return "the End Site of " + shown(motion_.skeleton.joints[joint.parent].name);
  }

  // Bounds every line before anything is copied out of one (names, messages). Skipped when the
  // whole input is shorter than the limit.
  Status check_line_lengths() const {
    const auto limit = static_cast<size_t>(std::max(limits_.max_line_bytes, 1L));
    if (text_.size() <= limit) return {};
    const char* p = text_.data();
    const char* end = p + text_.size();
    long line = 1;
    while (p != end) {
      const void* found = std::memchr(p, '\n', static_cast<size_t>(end - p));
      const char* line_end = found ? static_cast<const char*>(found) : end;
      if (static_cast<size_t>(line_end - p) > limit) {
        return fail(line,
                    "line is " + std::to_string(line_end - p) +
                        " bytes long, more than the limit of " + std::to_string(limit) +
                        " (BvhLimits::max_line_bytes)",
                    ErrorCode::kLimitExceeded);
      }
      p = found ? line_end + 1 : end;
      ++line;
    }
    return {};
  }

  Status parse_hierarchy() {
    scan_.skip_bom();
    std::string_view token = scan_.next_token();
    if (!keyword_is(token, "hierarchy")) {
      return fail(scan_.line(), token.empty() ? "empty input: expected HIERARCHY"
                                              : "expected HIERARCHY, found " + shown(token));
    }
    token = scan_.next_token();
    if (!keyword_is(token, "root")) {
      return fail(scan_.line(), "expected ROOT after HIERARCHY, found " + describe_any(token));
    }
    MOTIONDB_TRY_STATUS(open_joint(-1, /*end_site=*/false));
    while (!stack_.empty()) {
      token = scan_.next_token();
      const long line = scan_.line();
      OpenBlock& top = stack_.back();
      const bool in_end_site = motion_.skeleton.joints[top.joint].end_site;
      if (token.empty()) {
        return fail(scan_.end_line(), "input ends inside the block of " + joint_label(top.joint) +
                                          " opened at line " + std::to_string(top.open_line) +
                                          ": missing '}'");
      } else if (keyword_is(token, "offset")) {
        if (top.has_offset) return fail(line, "second OFFSET in " + joint_label(top.joint));
        if (top.has_children) {
          return fail(line, "OFFSET of " + joint_label(top.joint) + " after its child joints");
        }
        MOTIONDB_TRY_STATUS(parse_offset(top.joint));
        top.has_offset = true;
      } else if (keyword_is(token, "channels")) {
        if (in_end_site) return fail(line, "an End Site cannot have CHANNELS");
        if (top.has_channels) return fail(line, "second CHANNELS in " + joint_label(top.joint));
        if (top.has_children) {
          return fail(line, "CHANNELS of " + joint_label(top.joint) + " after its child joints");
        }
        MOTIONDB_TRY_STATUS(parse_channels(top.joint));
        top.has_channels = true;
      } else if (keyword_is(token, "joint") || keyword_is(token, "end")) {
        const bool end_site = keyword_is(token, "end");
        if (in_end_site) return fail(line, "an End Site cannot have child joints");
        if (!top.has_offset) {
          return fail(line, joint_label(top.joint) + " has no OFFSET before its first child");
        }
        if (end_site) {
          const std::string_view site = scan_.next_token_on_line();
          if (!keyword_is(site, "site")) {
            return fail(line, "expected 'End Site', found 'End' followed by " + describe(site));
          }
        }
        top.has_children = true;
        MOTIONDB_TRY_STATUS(open_joint(top.joint, end_site));
      } else if (token == "}") {
        if (!top.has_offset) return fail(line, joint_label(top.joint) + " has no OFFSET");
        root_closed_line_ = line;
        stack_.pop_back();
      } else if (keyword_is(token, "motion")) {
        return fail(line, "MOTION before the block of " + joint_label(top.joint) +
                              " (opened at line " + std::to_string(top.open_line) +
                              ") is closed: missing '}'");
      } else if (keyword_is(token, "root")) {
        return fail(line, "ROOT inside the block of " + joint_label(top.joint));
      } else {
        return fail(line,
                    "unexpected " + shown(token) + " in the block of " + joint_label(top.joint));
      }
    }
    token = scan_.next_token();
    const long line = scan_.line();
    if (keyword_is(token, "motion")) {
      if (!scan_.at_line_end()) {
        return fail(line, "unexpected " + shown(scan_.next_token_on_line()) + " after MOTION");
      }
      return {};
    }
    const std::string closed =
        " (the root's block closed at line " + std::to_string(root_closed_line_) + ")";
    if (token.empty()) {
      return fail(scan_.end_line(), "input ends after the hierarchy: no MOTION section");
    }
    if (token == "}") return fail(line, "unmatched '}'" + closed);
    if (keyword_is(token, "joint") || keyword_is(token, "end") || keyword_is(token, "offset") ||
        keyword_is(token, "channels")) {
      return fail(line, shown(token) + " outside any joint's braces" + closed);
    }
    if (keyword_is(token, "root")) {
      return fail(line, "a second ROOT: only one skeleton per file is supported",
                  ErrorCode::kUnsupported);
    }
    return fail(line, "expected MOTION after the hierarchy, found " + shown(token));
  }

  std::string describe_any(std::string_view token) const {
    return token.empty() ? std::string("the end of the input") : shown(token);
  }

  // After ROOT, JOINT or End Site: reads the name (not for End Site) and the opening brace.
  Status open_joint(int parent, bool end_site) {
    const long line = scan_.line();
    Joint joint;
    joint.parent = parent;
    joint.end_site = end_site;
    joint.first_channel = column_;
    const char* keyword = parent < 0 ? "ROOT" : "JOINT";
    if (!end_site) {
      const std::string_view name = scan_.next_token_on_line();
      if (name.empty() || is_brace(name[0])) {
        return fail(line, std::string(keyword) + " without a name");
      }
      if (!names_.insert(name).second) {
        return fail(line, "duplicate joint name " + shown(name));
      }
      joint.name = std::string(name);
    }
    if (!scan_.at_line_end() && *scan_.pos() != '{') {
      return fail(line, "unexpected " + shown(scan_.next_token_on_line()) + " after " +
                            (end_site ? std::string("End Site")
                                      : std::string(keyword) + " " + shown(joint.name)));
    }
    const std::string_view brace = scan_.next_token();
    if (brace != "{") {
      return fail(scan_.line(), "expected '{' after " +
                                    (end_site ? std::string("End Site")
                                              : std::string(keyword) + " " + shown(joint.name)) +
                                    ", found " + describe_any(brace));
    }
    if (motion_.skeleton.num_joints() >= limits_.max_joints) {
      return fail(line,
                  "more than " + std::to_string(limits_.max_joints) +
                      " joints (BvhLimits::max_joints; End Sites count)",
                  ErrorCode::kLimitExceeded);
    }
    if (static_cast<long>(stack_.size()) >= limits_.max_depth) {
      return fail(line,
                  "joints nested more than " + std::to_string(limits_.max_depth) +
                      " deep (BvhLimits::max_depth)",
                  ErrorCode::kLimitExceeded);
    }
    motion_.skeleton.joints.push_back(std::move(joint));
    stack_.push_back(OpenBlock{motion_.skeleton.num_joints() - 1, line});
    return {};
  }

  Status parse_offset(int joint_index) {
    const long line = scan_.line();
    Eigen::Vector3d offset;
    for (int axis = 0; axis < 3; ++axis) {
      const std::string_view token = scan_.next_token_on_line();
      if (token.empty()) {
        return fail(line, "OFFSET of " + joint_label(joint_index) + " needs 3 numbers, found " +
                              std::to_string(axis));
      }
      switch (parse_double(token, &offset[axis])) {
        case NumberStatus::kOk:
          break;
        case NumberStatus::kNotFinite:
        case NumberStatus::kOutOfRange:
          return fail(line,
                      "OFFSET of " + joint_label(joint_index) + " is not finite: " + shown(token));
        case NumberStatus::kNotANumber:
          return fail(line, "OFFSET of " + joint_label(joint_index) + ": " + shown(token) +
                                " is not a number");
      }
    }
    if (!scan_.at_line_end()) {
      return fail(line, "OFFSET of " + joint_label(joint_index) + " has more than 3 numbers");
    }
    // The largest unit the guess knows is the millimetre, so this bounds every offset to
    // kMaxAbsCoordinateMetres whatever the guess.
    constexpr double kMaxAbsOffset = kMaxAbsCoordinateMetres / 0.001;
    if (!(offset.cwiseAbs().maxCoeff() <= kMaxAbsOffset)) {
      return fail(line, "OFFSET of " + joint_label(joint_index) + " lies " +
                            number_text(offset.cwiseAbs().maxCoeff()) +
                            " units from its parent, beyond the physical range (" +
                            number_text(kMaxAbsCoordinateMetres) + " m)");
    }
    motion_.skeleton.joints[joint_index].offset = offset;
    return {};
  }

  Status parse_channels(int joint_index) {
    const long line = scan_.line();
    Joint& joint = motion_.skeleton.joints[joint_index];
    const std::string_view count_token = scan_.next_token_on_line();
    long count = 0;
    const auto [ptr, ec] =
        std::from_chars(count_token.data(), count_token.data() + count_token.size(), count);
    if (count_token.empty() || ec != std::errc() ||
        ptr != count_token.data() + count_token.size() || count < 0) {
      return fail(line, "CHANNELS of " + joint_label(joint_index) +
                            " needs a channel count, found " + describe(count_token));
    }
    if (count > limits_.max_channels_per_joint) {
      return fail(line,
                  "CHANNELS of " + joint_label(joint_index) + " declares " + std::to_string(count) +
                      " channels, more than the limit of " +
                      std::to_string(limits_.max_channels_per_joint) +
                      " (BvhLimits::max_channels_per_joint)",
                  ErrorCode::kLimitExceeded);
    }
    long listed = 0;
    for (std::string_view name = scan_.next_token_on_line(); !name.empty();
         name = scan_.next_token_on_line(), ++listed) {
      if (listed >= count) continue;
      ChannelType type;
      if (!parse_channel_name(name, &type)) {
        return fail(line, "unknown channel name " + shown(name) + " in " +
                              joint_label(joint_index) +
                              " (expected Xposition, Yposition, Zposition, Xrotation, Yrotation "
                              "or Zrotation)");
      }
      for (ChannelType seen : joint.channels) {
        if (seen == type) {
          return fail(line, "channel " + std::string(channel_name(type)) + " listed twice in " +
                                joint_label(joint_index));
        }
      }
      joint.channels.push_back(type);
    }
    if (listed != count) {
      return fail(line, "CHANNELS of " + joint_label(joint_index) + " declares " +
                            std::to_string(count) + " channels but lists " +
                            std::to_string(listed));
    }
    joint.first_channel = column_;
    column_ += static_cast<int>(count);
    return {};
  }

  // "Frames: N" and "Frame Time: T", in either order, on their own lines, with any blanks around
  // the colon.
  Status parse_motion_header() {
    bool have_frames = false;
    bool have_time = false;
    while (!have_frames || !have_time) {
      scan_.skip_space();
      const long line = scan_.line();
      if (scan_.at_end()) {
        return fail(scan_.end_line(), have_frames ? "MOTION has no 'Frame Time:' line"
                                                  : "MOTION has no 'Frames:' line");
      }
      const char* field_start = scan_.pos();
      const bool is_frames = scan_.consume("frames") && !is_word_char_here();
      if (!is_frames) {
        scan_.rewind(field_start);
        const bool is_time = scan_.consume("frame") && skip_blanks_then("time");
        if (!is_time) {
          scan_.rewind(field_start);
          return fail(line, "expected 'Frames:' or 'Frame Time:' after MOTION, found " +
                                shown(scan_.next_token_on_line()));
        }
      }
      scan_.skip_blanks();
      scan_.consume_char(':');
      const std::string_view value = scan_.next_token_on_line();
      if (is_frames) {
        if (have_frames) return fail(line, "second 'Frames:' line");
        MOTIONDB_TRY_STATUS(parse_frame_count(value, line));
        have_frames = true;
      } else {
        if (have_time) return fail(line, "second 'Frame Time:' line");
        MOTIONDB_TRY_STATUS(parse_frame_time(value, line));
        have_time = true;
      }
      if (!scan_.at_line_end()) {
        return fail(line, "unexpected " + shown(scan_.next_token_on_line()) + " after " +
                              (is_frames ? "'Frames:'" : "'Frame Time:'") + " value");
      }
    }
    return {};
  }

  bool is_word_char_here() const {
    if (scan_.at_end()) return false;
    const char c = *scan_.pos();
    return !is_space(c) && c != ':';
  }
  bool skip_blanks_then(std::string_view word) {
    scan_.skip_blanks();
    return scan_.consume(word);
  }

  Status parse_frame_count(std::string_view value, long line) {
    long long frames = 0;
    const auto [ptr, ec] = std::from_chars(value.data(), value.data() + value.size(), frames);
    if (ec == std::errc::result_out_of_range) {
      return fail(line, "'Frames: " + std::string(value.substr(0, 40)) + "' is out of range",
                  ErrorCode::kLimitExceeded);
    }
    if (value.empty() || ec != std::errc() || ptr != value.data() + value.size() || frames < 0) {
      return fail(line,
                  "'Frames:' needs a frame count (a whole number >= 0), found " + describe(value));
    }
    if (frames > limits_.max_frames) {
      return fail(line,
                  "MOTION declares 'Frames: " + std::to_string(frames) +
                      "', more than the limit of " + std::to_string(limits_.max_frames) +
                      " (BvhLimits::max_frames)",
                  ErrorCode::kLimitExceeded);
    }
    declared_frames_ = frames;
    frames_line_ = line;
    return {};
  }

  Status parse_frame_time(std::string_view value, long line) {
    double frame_time = 0;
    switch (parse_double(value, &frame_time)) {
      case NumberStatus::kOk:
        break;
      case NumberStatus::kNotANumber:
        return fail(line, "'Frame Time:' needs a number of seconds, found " + describe(value));
      case NumberStatus::kOutOfRange:
      case NumberStatus::kNotFinite:
        return fail(
            line, "'Frame Time: " + std::string(value.substr(0, 40)) + "' is not a finite number");
    }
    if (frame_time <= 0) {
      return fail(line, "'Frame Time: " + std::string(value.substr(0, 40)) + "' must be positive");
    }
    const Status physical = check_frame_time(frame_time, at_line(source_, line));
    if (!physical.ok()) return physical.error();
    motion_.frame_time = frame_time;
    return {};
  }

  // The hot loop: one pass over the MOTION block, numbers parsed in place with std::from_chars,
  // no per-token allocation. Rows are stored directly into the channel matrix when the declared
  // count is plausible for the bytes left; otherwise (the count must be wrong) into a scratch
  // row, only to find the line of the error.
  Status parse_frames() {
    const int columns = column_;
    const char* p = scan_.pos();
    const char* const end = scan_.end();
    long line = scan_.line();
    if (columns == 0) {
      scan_.skip_space();
      if (!scan_.at_end()) {
        return fail(scan_.line(), "unexpected " + shown(scan_.next_token_on_line()) +
                                      ": the hierarchy declares no channels");
      }
      motion_.channels.resize(declared_frames_, 0);
      return {};
    }
    // A frame line holds at least one character and one separator per value.
    const auto remaining = static_cast<unsigned long long>(end - p);
    const unsigned long long max_plausible_rows = remaining / (2ULL * columns) + 1;
    const bool fits = static_cast<unsigned long long>(declared_frames_) <= max_plausible_rows;
    motion_.channels.resize(fits ? declared_frames_ : 0, columns);
    std::vector<double> scratch(fits ? 0 : static_cast<size_t>(columns));
    std::vector<double> scale(static_cast<size_t>(columns), 1.0);
    std::vector<double> bound(static_cast<size_t>(columns), value_bound(false));
    for (const Joint& joint : motion_.skeleton.joints) {
      for (size_t c = 0; c < joint.channels.size(); ++c) {
        if (!is_rotation(joint.channels[c])) continue;
        scale[joint.first_channel + c] = kRadiansPerDegree;
        bound[joint.first_channel + c] = value_bound(true);
      }
    }
    double* const data = motion_.channels.data();
    const double* const scales = scale.data();
    const double* const bounds = bound.data();

    long long row = 0;
    for (;;) {
      while (p != end && is_space(*p)) {
        if (*p == '\n') ++line;
        ++p;
      }
      if (p == end) break;
      if (row == declared_frames_) return extra_frame_lines(p, end, line);
      double* out = fits ? data + static_cast<size_t>(row) * columns : scratch.data();
      for (int c = 0; c < columns; ++c) {
        while (p != end && is_blank(*p)) ++p;
        if (p == end || *p == '\n') {
          return fail(line, "frame " + std::to_string(row + 1) + " has " + std::to_string(c) +
                                " values, expected " + std::to_string(columns) +
                                " (one per channel)");
        }
        double value;
        std::from_chars_result parsed = std::from_chars(p, end, value);
        if (parsed.ec != std::errc() && *p == '+' && end - p > 1 && p[1] != '-') {  // "+1.5"
          parsed = std::from_chars(p + 1, end, value);
        }
        if (parsed.ec != std::errc() || (parsed.ptr != end && !is_space(*parsed.ptr)) ||
            !(std::abs(value) <= bounds[c])) {  // also refuses NaN and infinities
          return bad_value(p, end, line, row, c);
        }
        out[c] = value * scales[c];
        p = parsed.ptr;
      }
      while (p != end && is_blank(*p)) ++p;
      if (p != end && *p != '\n') return extra_values(p, end, line, row, columns);
      ++row;
    }
    if (row < declared_frames_) {
      const long end_line = (line > 1 && text_.back() == '\n') ? line - 1 : line;
      return fail(frames_line_, "MOTION declares 'Frames: " + std::to_string(declared_frames_) +
                                    "' but only " + std::to_string(row) +
                                    " frame lines follow (the input ends at line " +
                                    std::to_string(end_line) + ")");
    }
    return {};
  }

  static std::string_view token_at(const char* p, const char* end) {
    const char* q = p;
    while (q != end && !is_space(*q)) ++q;
    return {p, static_cast<size_t>(q - p)};
  }

  Error bad_value(const char* p, const char* end, long line, long long row, int column) const {
    const std::string_view token = token_at(p, end);
    double value;
    const NumberStatus status = parse_double(token, &value);
    const std::string where =
        " (frame " + std::to_string(row + 1) + ", value " + std::to_string(column + 1) + ")";
    if (status == NumberStatus::kNotFinite || status == NumberStatus::kOutOfRange) {
      return fail(line, "value " + shown(token) + " is not a finite number" + where);
    }
    if (status == NumberStatus::kOk) {
      const bool rotation = is_rotation(channel_at(column));
      return fail(
          line,
          "value " + shown(token) + " is beyond the physical range of a " +
              (rotation ? "rotation (" : "position (") + number_text(value_bound(rotation)) +
              (rotation ? " degrees)"
                        : " in this file's unit: " + number_text(kMaxAbsCoordinateMetres) + " m)") +
              where);
    }
    return fail(line, "expected a number, found " + shown(token) + where);
  }

  // The largest magnitude a channel value may have (motion.h): degrees for rotations, the file's
  // unit (as guessed from the hierarchy) for positions.
  double value_bound(bool rotation) const {
    return rotation ? kMaxAbsAngleDegrees
                    : kMaxAbsCoordinateMetres / motion_.skeleton.metres_per_unit;
  }

  ChannelType channel_at(int column) const {
    for (const Joint& joint : motion_.skeleton.joints) {
      const int local = column - joint.first_channel;
      if (local >= 0 && local < static_cast<int>(joint.channels.size())) {
        return joint.channels[static_cast<size_t>(local)];
      }
    }
    return ChannelType::kXposition;
  }

  Error extra_values(const char* p, const char* end, long line, long long row, int columns) const {
    double value;
    if (parse_double(token_at(p, end), &value) == NumberStatus::kNotANumber) {
      return fail(line, "unexpected " + shown(token_at(p, end)) + " after the " +
                            std::to_string(columns) + " values of frame " +
                            std::to_string(row + 1));
    }
    long values = columns;
    while (p != end && *p != '\n') {
      if (is_blank(*p)) {
        ++p;
        continue;
      }
      ++values;
      while (p != end && !is_space(*p)) ++p;
    }
    return fail(line, "frame " + std::to_string(row + 1) + " has " + std::to_string(values) +
                          " values, expected " + std::to_string(columns) + " (one per channel)");
  }

  // A non-blank line after the last declared frame: either more frames than declared or trailing
  // text.
  Error extra_frame_lines(const char* p, const char* end, long line) const {
    const std::string_view token = token_at(p, end);
    double value;
    if (parse_double(token, &value) == NumberStatus::kNotANumber) {
      return fail(line, "unexpected " + shown(token) +
                            " after the last frame (MOTION declares "
                            "'Frames: " +
                            std::to_string(declared_frames_) + "' at line " +
                            std::to_string(frames_line_) + ")");
    }
    long long lines = declared_frames_;
    while (p != end) {
      const void* found = std::memchr(p, '\n', static_cast<size_t>(end - p));
      const char* line_end = found ? static_cast<const char*>(found) : end;
      bool blank = true;
      for (const char* q = p; q != line_end && blank; ++q) blank = is_blank(*q);
      if (!blank) ++lines;
      p = found ? line_end + 1 : end;
    }
    return fail(line, "MOTION declares 'Frames: " + std::to_string(declared_frames_) + "' (line " +
                          std::to_string(frames_line_) + ") but " + std::to_string(lines) +
                          " frame lines follow");
  }

  std::string_view text_;
  std::string_view source_;
  BvhLimits limits_;
  Scanner scan_;
  Motion motion_;
  std::vector<OpenBlock> stack_;
  std::unordered_set<std::string_view> names_;
  int column_ = 0;
  long root_closed_line_ = 0;
  long long declared_frames_ = 0;
  long frames_line_ = 0;
};

}  // namespace

Result<Motion> parse_bvh(std::string_view text, std::string_view source_name,
                         const BvhLimits& limits) {
  try {
    return BvhParser(text, source_name, limits).parse();
  } catch (const std::bad_alloc&) {
    return Error(ErrorCode::kLimitExceeded, std::string(source_name),
                 "out of memory while parsing BVH");
  } catch (const std::exception& e) {
    return Error(ErrorCode::kInternal, std::string(source_name), e.what());
  }
}

Result<Motion> read_bvh(const std::filesystem::path& path, const BvhLimits& limits) {
  ReadFileOptions options;
  options.what = "BVH file";
  options.max_line_bytes = static_cast<size_t>(std::max(limits.max_line_bytes, 1L));
  options.line_limit_note = " (BvhLimits::max_line_bytes); stopped reading";
  MOTIONDB_TRY(const std::string text, read_file(path, options));
  return parse_bvh(text, path.string(), limits);
}

}  // namespace motiondb
