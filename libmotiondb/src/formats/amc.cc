// Acclaim AMC reader: one frame number line, then one line per bone with its dof values, in the
// dof order the ASF declared (asf.cc explains how dofs become channels).
#include <algorithm>
#include <cmath>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

#include "asf_amc_lexer.h"
#include "motiondb/asf_amc.h"

namespace motiondb {
namespace {

using namespace asf_amc_lexer;  // NOLINT(build/namespaces): the shared Acclaim vocabulary

// ---------------------------------------------------------------------------------------------
// AMC

struct AmcBone {
  int joint = 0;
  int first_channel = 0;
  int count = 0;
};

class AmcParser {
 public:
  AmcParser(std::string_view text, std::string_view source, const AsfSkeleton& asf,
            const AsfLimits& limits)
      // The longest valid AMC line is a bone name and its at most 6 values.
      : text_(text), scanner_(text, kMaxAmcTokens), source_(source), asf_(asf), limits_(limits) {}

  Result<Motion> run(double frame_time);

 private:
  Error error(long line, std::string what, ErrorCode code = ErrorCode::kInvalidInput) const {
    return error_at(code, source_, line, std::move(what));
  }
  void index_skeleton();
  Status reserve_rows(std::string_view text);
  Status start_frame(const TokenLine& line);
  Status finish_frame(long line);
  Status read_bone(const TokenLine& line);

  std::string_view text_;
  Scanner scanner_;
  std::string_view source_;
  const AsfSkeleton& asf_;
  AsfLimits limits_;

  std::unordered_map<std::string_view, AmcBone> bones_;
  std::vector<double> rest_row_;  // channel values of an absent bone: 0 rotation, offset position
  std::vector<double> data_;      // frames x channels, row-major
  std::vector<long> seen_in_frame_;  // per joint: frame count when last given, for duplicates
  long frames_ = 0;
  long long frame_number_ = 0;
  long frame_line_ = 0;
  int num_channels_ = 0;
  bool degrees_ = true;
  bool fully_specified_ = false;
  bool seen_angle_keyword_ = false;
};

void AmcParser::index_skeleton() {
  const Skeleton& skeleton = asf_.skeleton;
  num_channels_ = skeleton.num_channels();
  rest_row_.assign(static_cast<size_t>(num_channels_), 0.0);
  seen_in_frame_.assign(static_cast<size_t>(skeleton.num_joints()), 0);
  for (int j = 0; j < skeleton.num_joints(); ++j) {
    const Joint& joint = skeleton.joints[j];
    if (joint.end_site) continue;
    bones_.emplace(joint.name,
                   AmcBone{j, joint.first_channel, static_cast<int>(joint.channels.size())});
    for (size_t c = 0; c < joint.channels.size(); ++c) {
      if (!is_rotation(joint.channels[c])) {
        rest_row_[joint.first_channel + c] = joint.offset[channel_axis(joint.channels[c])];
      }
    }
  }
}

// Counts the frame number lines (first word all digits, as in run()) before anything is
// allocated: a bone absent from a frame is at rest, so a few bytes of text ("17\n") cost a whole
// row of the channel matrix, and frames x channels must stay within AsfLimits::max_values.
Status AmcParser::reserve_rows(std::string_view text) {
  long long frames = 0;
  long line = 0;
  size_t pos = 0;
  while (pos < text.size()) {
    size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    ++line;
    size_t i = pos;
    while (i < end && is_space(text[i])) ++i;
    const size_t start = i;
    while (i < end && !is_space(text[i]) && text[i] != '#' && text[i] != '(' && text[i] != ')') {
      ++i;
    }
    pos = end + 1;
    if (!all_digits(text.substr(start, i - start))) continue;
    ++frames;
    if (frames * num_channels_ > limits_.max_values) {
      return error(line,
                   "frame line " + std::to_string(frames) + " makes " +
                       std::to_string(frames * num_channels_) + " channel values (" +
                       std::to_string(num_channels_) +
                       " channels per frame), more than the limit of " +
                       std::to_string(limits_.max_values) + " (AsfLimits::max_values)",
                   ErrorCode::kLimitExceeded);
    }
  }
  data_.reserve(static_cast<size_t>(frames * num_channels_));
  return {};
}

Status AmcParser::start_frame(const TokenLine& line) {
  if (line.tokens.size() != 1) {
    return error(line.number, "a frame number line must hold only the number, got " +
                                  std::to_string(line.tokens.size()) + " tokens");
  }
  long long number = 0;
  const std::string_view token = line.tokens[0];
  const auto [ptr, ec] = std::from_chars(token.data(), token.data() + token.size(), number);
  if (ec != std::errc() || ptr != token.data() + token.size() || number > limits_.max_frames) {
    return error(line.number,
                 "frame number " + quote_token(token) + " is beyond the limit of " +
                     std::to_string(limits_.max_frames) + " frames",
                 ErrorCode::kLimitExceeded);
  }
  if (frames_ > 0) {
    MOTIONDB_TRY_STATUS(finish_frame(line.number));
    if (number != frame_number_ + 1) {
      return error(line.number, "frame number " + std::to_string(number) + " does not follow " +
                                    std::to_string(frame_number_) +
                                    " (frame numbers must count up by one)");
    }
  }
  if (frames_ >= limits_.max_frames) {
    return error(line.number, "more than " + std::to_string(limits_.max_frames) + " frames",
                 ErrorCode::kLimitExceeded);
  }
  frame_number_ = number;
  frame_line_ = line.number;
  ++frames_;
  data_.insert(data_.end(), rest_row_.begin(), rest_row_.end());
  return {};
}

// A :FULLY-SPECIFIED file must give every bone that has dofs in every frame; a frame that lacks
// one is most likely a truncated file, not a rest pose.
Status AmcParser::finish_frame(long line) {
  if (!fully_specified_) return {};
  for (int j = 0; j < asf_.skeleton.num_joints(); ++j) {
    const Joint& joint = asf_.skeleton.joints[j];
    if (joint.end_site || joint.channels.empty()) continue;
    if (seen_in_frame_[j] != frames_) {
      return error(line, "frame " + std::to_string(frame_number_) + " (line " +
                             std::to_string(frame_line_) + ") lacks bone " +
                             quote_token(joint.name) + " although the file is :FULLY-SPECIFIED");
    }
  }
  return {};
}

Status AmcParser::read_bone(const TokenLine& line) {
  const std::string_view name = line.tokens[0];
  if (frames_ == 0) {
    return error(line.number, "bone data " + quote_token(name) + " before the first frame number");
  }
  const auto it = bones_.find(name);
  if (it == bones_.end()) {
    return error(line.number, "unknown bone " + quote_token(name) + " (not in the ASF skeleton)");
  }
  const AmcBone& bone = it->second;
  if (seen_in_frame_[bone.joint] == frames_) {
    return error(line.number, "bone " + quote_token(name) + " appears twice in frame " +
                                  std::to_string(frame_number_) +
                                  " (a frame number line may be missing)");
  }
  seen_in_frame_[bone.joint] = frames_;
  const size_t given = line.tokens.size() - 1;
  if (given != static_cast<size_t>(bone.count)) {
    return error(line.number, "bone " + quote_token(name) + " has " + std::to_string(given) +
                                  " value(s), the ASF declares " + std::to_string(bone.count) +
                                  " dof(s)");
  }
  const Joint& joint = asf_.skeleton.joints[bone.joint];
  double* row = data_.data() + static_cast<size_t>(frames_ - 1) * num_channels_;
  for (int k = 0; k < bone.count; ++k) {
    double value = 0.0;
    if (!parse_finite(line.tokens[1 + k], &value)) {
      return error(line.number, "bone " + quote_token(name) + ": value " + std::to_string(k + 1) +
                                    " is not a finite number: " + quote_token(line.tokens[1 + k]));
    }
    const int c = bone.count - 1 - k;  // channels are the dofs reversed (see top of file)
    const ChannelType type = joint.channels[c];
    double stored = 0.0;
    if (is_rotation(type)) {
      stored = degrees_ ? value * kDegreesToRadians : value;
    } else {
      stored = joint.offset[channel_axis(type)] + value;
    }
    const bool physical =
        is_rotation(type)
            ? std::abs(stored) <= kMaxAbsAngleDegrees * kDegreesToRadians
            : std::abs(stored) * asf_.skeleton.metres_per_unit <= kMaxAbsCoordinateMetres;
    if (!physical) {  // also refuses a sum that overflowed
      return error(
          line.number,
          "bone " + quote_token(name) + ": value " + std::to_string(k + 1) + " (" +
              quote_token(line.tokens[1 + k]) + ") is beyond the physical range of a " +
              (is_rotation(type) ? "rotation (" : "position (") +
              number_text(is_rotation(type) ? kMaxAbsAngleDegrees : kMaxAbsCoordinateMetres) +
              (is_rotation(type) ? " degrees)" : " m)"));
    }
    row[bone.first_channel + c] = stored;
  }
  return {};
}

Result<Motion> AmcParser::run(double frame_time) {
  MOTIONDB_TRY_STATUS(check_frame_time(frame_time, source_));
  MOTIONDB_TRY_STATUS(asf_.skeleton.validate(source_));
  index_skeleton();
  MOTIONDB_TRY_STATUS(reserve_rows(text_));
  degrees_ = asf_.angles_in_degrees;

  TokenLine line;
  while (scanner_.next(&line)) {
    MOTIONDB_TRY_STATUS(check_line_lengths(scanner_, source_));
    const std::string_view first = line.tokens[0];
    if (is_keyword(first)) {
      const bool known = iequals(first, ":FULLY-SPECIFIED") || iequals(first, ":DEGREES") ||
                         iequals(first, ":RADIANS");
      if (!known) {
        return error(line.number, "unknown AMC keyword " + quote_token(first),
                     ErrorCode::kUnsupported);
      }
      if (frames_ > 0) return error(line.number, quote_token(first) + " after the first frame");
      if (line.tokens.size() != 1) return error(line.number, "text after " + quote_token(first));
      if (iequals(first, ":FULLY-SPECIFIED")) {
        fully_specified_ = true;
      } else {
        const bool degrees = iequals(first, ":DEGREES");
        if (seen_angle_keyword_ && degrees != degrees_) {
          return error(line.number, "both :DEGREES and :RADIANS given");
        }
        seen_angle_keyword_ = true;
        degrees_ = degrees;
      }
    } else if (all_digits(first)) {
      MOTIONDB_TRY_STATUS(start_frame(line));
    } else {
      MOTIONDB_TRY_STATUS(read_bone(line));
    }
  }
  if (frames_ == 0) return error(scanner_.last_line(), "no frames");
  MOTIONDB_TRY_STATUS(finish_frame(scanner_.last_line()));

  Motion motion;
  motion.skeleton = asf_.skeleton;
  motion.frame_time = frame_time;
  motion.channels = Eigen::Map<const ChannelMatrix>(data_.data(), frames_, num_channels_);
  return motion;
}

}  // namespace

Result<Motion> parse_amc(std::string_view text, std::string_view source_name,
                         const AsfSkeleton& skeleton, double frame_time, const AsfLimits& limits) {
  return guarded(source_name,
                 [&] { return AmcParser(text, source_name, skeleton, limits).run(frame_time); });
}

Result<Motion> read_amc(const std::filesystem::path& path, const AsfSkeleton& skeleton,
                        double frame_time, const AsfLimits& limits) {
  return guarded(path.string(), [&]() -> Result<Motion> {
    MOTIONDB_TRY(const std::string text, read_text(path));
    return parse_amc(text, path.string(), skeleton, frame_time, limits);
  });
}

}  // namespace motiondb
