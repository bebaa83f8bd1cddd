// Acclaim ASF reader; amc.cc reads AMC motions, asf_amc_lexer.h holds what both share.
//
// Acclaim ASF/AMC reader. The text is scanned line by line (comments from '#' to the end of the
// line, CRLF or LF, parentheses as tokens of their own), checked completely, and only then turned
// into the Skeleton/Motion model, so that a bad file never produces a half-built skeleton.
//
// Rotation order. Acclaim applies the first listed rotation first, about the fixed (parent) axes:
// `axis a b c XYZ` is C = Rz(c) Ry(b) Rx(a), and `dof rx ry rz` is M = Rz Ry Rx (the CMU viewer and
// the common CMU parsers agree). Our Joint composes its rotation channels in listed order
// (R = R(ch0) R(ch1) R(ch2)), so a bone's channels are its dofs in REVERSE order; parse_amc maps
// the k-th AMC value of a bone with n dofs to channel n-1-k.
//
// Translation dofs (the root's TX TY TZ, rare tx/ty/tz on bones) are displacements from the joint's
// rest offset: the stored channel value is offset component + AMC value, because our FK lets a
// position channel replace its offset component (the BVH convention).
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
// ASF

struct BoneDef {
  std::string name;
  long begin_line = 0;
  long name_line = 0;
  bool has_direction = false;
  Eigen::Vector3d direction = Eigen::Vector3d::Zero();
  bool has_length = false;
  double length = 0.0;
  Eigen::Vector3d axis_angles = Eigen::Vector3d::Zero();  // file's angle unit
  std::string axis_order = "XYZ";
  std::vector<ChannelType> dofs;     // declared order
  std::vector<AsfBoneLimit> limits;  // declared order, file units; empty or one per dof
  int parent = -1;                   // bone index, -1 = root
  long parent_line = 0;              // :hierarchy line that gave the parent
  std::vector<int> children;
};

class AsfParser {
 public:
  AsfParser(std::string_view text, std::string_view source, const AsfLimits& limits)
      // The longest valid ASF line is a :hierarchy line naming a parent and its children.
      : scanner_(text, static_cast<size_t>(std::max(limits.max_bones, 0L)) + 16),
        source_(source),
        limits_(limits) {}

  Result<AsfSkeleton> run();

 private:
  Error error(long line, std::string what, ErrorCode code = ErrorCode::kInvalidInput) const {
    return error_at(code, source_, line, std::move(what));
  }
  bool at_section_end() {
    return scanner_.peek() == nullptr || is_keyword(scanner_.peek()->tokens[0]);
  }
  Status expect_count(const TokenLine& line, size_t count, std::string_view what) const;
  Status read_vector(const TokenLine& line, size_t first, Eigen::Vector3d* out) const;

  Status parse_units(const TokenLine& header);
  Status parse_root(const TokenLine& header);
  Status parse_bonedata();
  Status parse_bone(long begin_line);
  Status parse_dofs(const TokenLine& line, BoneDef* bone) const;
  Status parse_limits(TokenLine line, BoneDef* bone);
  Status parse_hierarchy(const TokenLine& header);
  void skip_section();
  Result<AsfSkeleton> build();

  Scanner scanner_;
  std::string_view source_;
  AsfLimits limits_;

  std::string name_;
  double length_unit_ = 1.0;
  bool degrees_ = true;
  std::vector<ChannelType> root_order_;
  std::string root_axis_order_ = "XYZ";
  Eigen::Vector3d root_position_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d root_orientation_ = Eigen::Vector3d::Zero();
  std::vector<BoneDef> bones_;
  std::unordered_map<std::string, int> bone_index_;
  std::vector<int> root_children_;  // in :hierarchy order
  bool seen_units_ = false, seen_root_ = false, seen_bonedata_ = false, seen_hierarchy_ = false;
};

Status AsfParser::expect_count(const TokenLine& line, size_t count, std::string_view what) const {
  if (line.tokens.size() != count + 1) {
    return error(line.number, quote_token(line.tokens[0]) + " takes " + std::string(what) +
                                  ", got " + std::to_string(line.tokens.size() - 1) + " value(s)");
  }
  return {};
}

Status AsfParser::read_vector(const TokenLine& line, size_t first, Eigen::Vector3d* out) const {
  for (size_t i = 0; i < 3; ++i) {
    double value = 0.0;
    if (!parse_finite(line.tokens[first + i], &value)) {
      return error(line.number,
                   quote_token(line.tokens[0]) + ": value " + std::to_string(i + 1) +
                       " is not a finite number: " + quote_token(line.tokens[first + i]));
    }
    (*out)[static_cast<int>(i)] = value;
  }
  return {};
}

Result<AsfSkeleton> AsfParser::run() {
  TokenLine line;
  while (scanner_.next(&line)) {
    MOTIONDB_TRY_STATUS(check_line_lengths(scanner_, source_));
    const std::string_view key = line.tokens[0];
    auto once = [&](bool* seen) -> Status {
      if (*seen) return error(line.number, "section " + quote_token(key) + " appears twice");
      *seen = true;
      return {};
    };
    if (iequals(key, ":version")) {
      continue;
    } else if (iequals(key, ":name")) {
      if (line.tokens.size() > 1) name_ = std::string(line.tokens[1]);
    } else if (iequals(key, ":documentation") || iequals(key, ":skin")) {
      skip_section();
    } else if (iequals(key, ":units")) {
      MOTIONDB_TRY_STATUS(once(&seen_units_));
      MOTIONDB_TRY_STATUS(parse_units(line));
    } else if (iequals(key, ":root")) {
      MOTIONDB_TRY_STATUS(once(&seen_root_));
      MOTIONDB_TRY_STATUS(parse_root(line));
    } else if (iequals(key, ":bonedata")) {
      MOTIONDB_TRY_STATUS(once(&seen_bonedata_));
      MOTIONDB_TRY_STATUS(parse_bonedata());
    } else if (iequals(key, ":hierarchy")) {
      MOTIONDB_TRY_STATUS(once(&seen_hierarchy_));
      MOTIONDB_TRY_STATUS(parse_hierarchy(line));
    } else if (is_keyword(key)) {
      return error(line.number, "unknown section " + quote_token(key), ErrorCode::kUnsupported);
    } else {
      return error(line.number,
                   "expected a section keyword (':units', ':root', ':bonedata', "
                   "':hierarchy', ...), got " +
                       quote_token(key));
    }
  }
  MOTIONDB_TRY_STATUS(check_line_lengths(scanner_, source_));
  return build();
}

void AsfParser::skip_section() {
  TokenLine ignored;
  while (!at_section_end()) scanner_.next(&ignored);
}

Status AsfParser::parse_units(const TokenLine& header) {
  if (header.tokens.size() > 1) {
    return error(header.number, "':units' takes its values on the following lines");
  }
  TokenLine line;
  while (!at_section_end()) {
    scanner_.next(&line);
    const std::string_view key = line.tokens[0];
    if (iequals(key, "angle")) {
      MOTIONDB_TRY_STATUS(expect_count(line, 1, "one value (deg or rad)"));
      if (iequals(line.tokens[1], "deg") || iequals(line.tokens[1], "degrees")) {
        degrees_ = true;
      } else if (iequals(line.tokens[1], "rad") || iequals(line.tokens[1], "radians")) {
        degrees_ = false;
      } else {
        return error(line.number, "unknown angle unit " + quote_token(line.tokens[1]) +
                                      " (expected deg or rad)");
      }
    } else if (iequals(key, "length") || iequals(key, "mass")) {
      MOTIONDB_TRY_STATUS(expect_count(line, 1, "one number"));
      double value = 0.0;
      if (!parse_finite(line.tokens[1], &value) || value <= 0.0) {
        return error(line.number, std::string(key) + " unit must be a positive number, got " +
                                      quote_token(line.tokens[1]));
      }
      if (iequals(key, "length")) length_unit_ = value;
    } else {
      return error(line.number,
                   "unknown unit " + quote_token(key) + " (expected mass, length or angle)");
    }
  }
  return {};
}

Status AsfParser::parse_root(const TokenLine& header) {
  if (header.tokens.size() > 1) {
    return error(header.number, "':root' takes its values on the following lines");
  }
  TokenLine line;
  while (!at_section_end()) {
    scanner_.next(&line);
    const std::string_view key = line.tokens[0];
    if (iequals(key, "order")) {
      if (line.tokens.size() > 7) return error(line.number, "root order lists more than 6 dofs");
      root_order_.clear();
      for (size_t i = 1; i < line.tokens.size(); ++i) {
        static const char* const kNames[] = {"TX", "TY", "TZ", "RX", "RY", "RZ"};
        int found = -1;
        for (int k = 0; k < 6; ++k) {
          if (iequals(line.tokens[i], kNames[k])) found = k;
        }
        if (found < 0) {
          return error(line.number, "unknown root dof " + quote_token(line.tokens[i]) +
                                        " (expected TX TY TZ RX RY RZ)");
        }
        const ChannelType type = static_cast<ChannelType>(found);
        if (std::find(root_order_.begin(), root_order_.end(), type) != root_order_.end()) {
          return error(line.number, "root order repeats " + quote_token(line.tokens[i]));
        }
        root_order_.push_back(type);
      }
    } else if (iequals(key, "axis")) {
      MOTIONDB_TRY_STATUS(expect_count(line, 1, "one axis order such as XYZ"));
      root_axis_order_ = axis_order(line.tokens[1]);
      if (root_axis_order_.empty()) {
        return error(line.number, "bad axis order " + quote_token(line.tokens[1]) +
                                      " (expected a permutation of XYZ)");
      }
    } else if (iequals(key, "position") || iequals(key, "orientation")) {
      MOTIONDB_TRY_STATUS(expect_count(line, 3, "three numbers"));
      MOTIONDB_TRY_STATUS(
          read_vector(line, 1, iequals(key, "position") ? &root_position_ : &root_orientation_));
    } else {
      return error(line.number, "unknown root keyword " + quote_token(key));
    }
  }
  return {};
}

Status AsfParser::parse_bonedata() {
  TokenLine line;
  while (!at_section_end()) {
    scanner_.next(&line);
    if (!iequals(line.tokens[0], "begin") || line.tokens.size() != 1) {
      return error(line.number, "expected 'begin' of a bone, got " + quote_token(line.tokens[0]));
    }
    if (static_cast<long>(bones_.size()) >= limits_.max_bones) {
      return error(line.number, "more than " + std::to_string(limits_.max_bones) + " bones (limit)",
                   ErrorCode::kLimitExceeded);
    }
    MOTIONDB_TRY_STATUS(parse_bone(line.number));
  }
  return {};
}

Status AsfParser::parse_dofs(const TokenLine& line, BoneDef* bone) const {
  if (line.tokens.size() > 7) return error(line.number, "more than 6 dofs");
  bone->dofs.clear();
  for (size_t i = 1; i < line.tokens.size(); ++i) {
    static const char* const kNames[] = {"tx", "ty", "tz", "rx", "ry", "rz"};
    const std::string_view token = line.tokens[i];
    if (iequals(token, "l")) {
      return error(line.number,
                   "bone " + quote_token(bone->name) + ": the length dof 'l' is not supported",
                   ErrorCode::kUnsupported);
    }
    int found = -1;
    for (int k = 0; k < 6; ++k) {
      if (iequals(token, kNames[k])) found = k;
    }
    if (found < 0) {
      return error(line.number,
                   "unknown dof " + quote_token(token) + " (expected rx ry rz tx ty tz)");
    }
    const ChannelType type = static_cast<ChannelType>(found);
    if (std::find(bone->dofs.begin(), bone->dofs.end(), type) != bone->dofs.end()) {
      return error(line.number, "dof " + quote_token(token) + " repeats");
    }
    bone->dofs.push_back(type);
  }
  return {};
}

// limits (min max) (min max) ...: one pair per dof, continuing on the following lines that start
// with '('. Infinite bounds ("-inf", "inf") are allowed.
Status AsfParser::parse_limits(TokenLine line, BoneDef* bone) {
  const long first_line = line.number;
  if (bone->dofs.empty()) return error(line.number, "limits given before (or without) 'dof'");
  if (!bone->limits.empty()) return error(line.number, "limits given twice");
  size_t pos = 1;
  while (true) {
    while (pos < line.tokens.size()) {
      const auto& t = line.tokens;
      if (bone->limits.size() == bone->dofs.size()) {
        return error(line.number,
                     "more limit pairs than the " + std::to_string(bone->dofs.size()) + " dof(s)");
      }
      AsfBoneLimit limit;
      if (pos + 3 >= t.size() || t[pos] != "(" || t[pos + 3] != ")") {
        return error(line.number, "limits: expected '(min max)', got " + quote_token(t[pos]));
      }
      if (!parse_number(t[pos + 1], &limit.min) || !parse_number(t[pos + 2], &limit.max)) {
        return error(line.number, "limits: bounds must be numbers or +-inf, got (" +
                                      quote_token(t[pos + 1]) + " " + quote_token(t[pos + 2]) +
                                      ")");
      }
      if (limit.min > limit.max) {
        return error(line.number, "limits: minimum " + std::string(t[pos + 1]) +
                                      " is greater than maximum " + std::string(t[pos + 2]));
      }
      bone->limits.push_back(limit);
      pos += 4;
    }
    const TokenLine* next = scanner_.peek();
    if (bone->limits.size() == bone->dofs.size() || next == nullptr || next->tokens[0] != "(") {
      break;
    }
    scanner_.next(&line);
    pos = 0;
  }
  if (bone->limits.size() != bone->dofs.size()) {
    return error(first_line, "limits: " + std::to_string(bone->limits.size()) + " pair(s) for " +
                                 std::to_string(bone->dofs.size()) + " dof(s)");
  }
  return {};
}

Status AsfParser::parse_bone(long begin_line) {
  BoneDef bone;
  bone.begin_line = begin_line;
  TokenLine line;
  while (true) {
    if (at_section_end()) {
      return error(scanner_.peek() ? scanner_.peek()->number : scanner_.last_line(),
                   "bone block opened at line " + std::to_string(begin_line) + " has no 'end'");
    }
    scanner_.next(&line);
    const std::string_view key = line.tokens[0];
    if (iequals(key, "end")) {
      if (line.tokens.size() != 1) return error(line.number, "text after 'end'");
      break;
    } else if (iequals(key, "begin")) {
      return error(line.number,
                   "bone block opened at line " + std::to_string(begin_line) + " has no 'end'");
    } else if (iequals(key, "id")) {
      MOTIONDB_TRY_STATUS(expect_count(line, 1, "one value"));
    } else if (iequals(key, "name")) {
      MOTIONDB_TRY_STATUS(expect_count(line, 1, "one name"));
      bone.name = std::string(line.tokens[1]);
      bone.name_line = line.number;
    } else if (iequals(key, "direction")) {
      MOTIONDB_TRY_STATUS(expect_count(line, 3, "three numbers"));
      MOTIONDB_TRY_STATUS(read_vector(line, 1, &bone.direction));
      bone.has_direction = true;
    } else if (iequals(key, "length")) {
      MOTIONDB_TRY_STATUS(expect_count(line, 1, "one number"));
      if (!parse_finite(line.tokens[1], &bone.length) || bone.length < 0.0) {
        return error(line.number,
                     "bone length must be a number >= 0, got " + quote_token(line.tokens[1]));
      }
      bone.has_length = true;
    } else if (iequals(key, "axis")) {
      MOTIONDB_TRY_STATUS(expect_count(line, 4, "three angles and an axis order"));
      MOTIONDB_TRY_STATUS(read_vector(line, 1, &bone.axis_angles));
      bone.axis_order = axis_order(line.tokens[4]);
      if (bone.axis_order.empty()) {
        return error(line.number, "bad axis order " + quote_token(line.tokens[4]) +
                                      " (expected a permutation of XYZ)");
      }
    } else if (iequals(key, "dof")) {
      if (!bone.dofs.empty()) return error(line.number, "dof given twice");
      MOTIONDB_TRY_STATUS(parse_dofs(line, &bone));
      if (!bone.limits.empty()) return error(line.number, "dof after limits");
    } else if (iequals(key, "limits")) {
      MOTIONDB_TRY_STATUS(parse_limits(line, &bone));
    } else if (iequals(key, "bodymass") || iequals(key, "cofmass")) {
      MOTIONDB_TRY_STATUS(expect_count(line, 1, "one number"));
    } else {
      return error(line.number, "unknown bone keyword " + quote_token(key));
    }
  }
  if (bone.name.empty()) return error(begin_line, "bone has no 'name'");
  if (!bone.has_direction)
    return error(begin_line, "bone " + quote_token(bone.name) + " has no 'direction'");
  if (!bone.has_length)
    return error(begin_line, "bone " + quote_token(bone.name) + " has no 'length'");
  if (!(bone.direction * bone.length).allFinite()) {
    return error(begin_line, "bone " + quote_token(bone.name) + ": direction * length overflows");
  }
  if (iequals(bone.name, "root")) {
    return error(bone.name_line, "a bone may not be called 'root' (the root is implicit)");
  }
  if (all_digits(bone.name) || is_keyword(bone.name)) {
    return error(bone.name_line, "bone name " + quote_token(bone.name) +
                                     " cannot be used in an AMC file, where a number starts a "
                                     "frame and ':' a keyword");
  }
  const auto inserted = bone_index_.emplace(bone.name, static_cast<int>(bones_.size()));
  if (!inserted.second) {
    return error(bone.name_line,
                 "duplicate bone name " + quote_token(bone.name) + " (first defined at line " +
                     std::to_string(bones_[inserted.first->second].name_line) + ")");
  }
  bones_.push_back(std::move(bone));
  return {};
}

Status AsfParser::parse_hierarchy(const TokenLine& header) {
  if (header.tokens.size() > 1) {
    return error(header.number, "':hierarchy' takes its lines after 'begin' on the next line");
  }
  TokenLine line;
  if (at_section_end()) {
    return error(scanner_.last_line(), "':hierarchy' must start with a 'begin' line");
  }
  scanner_.next(&line);
  if (!iequals(line.tokens[0], "begin") || line.tokens.size() != 1) {
    return error(line.number, "':hierarchy' must start with a 'begin' line");
  }
  const long begin_line = line.number;
  while (true) {
    if (at_section_end()) {
      return error(
          scanner_.peek() ? scanner_.peek()->number : scanner_.last_line(),
          ":hierarchy block opened at line " + std::to_string(begin_line) + " has no 'end'");
    }
    scanner_.next(&line);
    if (iequals(line.tokens[0], "end")) {
      if (line.tokens.size() != 1) return error(line.number, "text after 'end'");
      return {};
    }
    int parent = -1;
    if (line.tokens[0] != "root") {
      const auto it = bone_index_.find(std::string(line.tokens[0]));
      if (it == bone_index_.end()) {
        return error(line.number, "unknown bone " + quote_token(line.tokens[0]) + " in :hierarchy");
      }
      parent = it->second;
    }
    for (size_t i = 1; i < line.tokens.size(); ++i) {
      if (line.tokens[i] == "root") {
        return error(line.number, "'root' cannot be the child of a bone");
      }
      const auto it = bone_index_.find(std::string(line.tokens[i]));
      if (it == bone_index_.end()) {
        return error(line.number, "unknown bone " + quote_token(line.tokens[i]) + " in :hierarchy");
      }
      BoneDef& child = bones_[it->second];
      if (it->second == parent) {
        return error(line.number, "bone " + quote_token(child.name) + " is its own parent");
      }
      if (child.parent_line != 0) {
        return error(line.number, "bone " + quote_token(child.name) +
                                      " already has a parent (line " +
                                      std::to_string(child.parent_line) + ")");
      }
      child.parent = parent;
      child.parent_line = line.number;
      (parent >= 0 ? bones_[parent].children : root_children_).push_back(it->second);
    }
  }
}

Result<AsfSkeleton> AsfParser::build() {
  const double angle_scale = degrees_ ? kDegreesToRadians : 1.0;
  auto to_channels = [](std::vector<ChannelType> dofs) {
    std::reverse(dofs.begin(), dofs.end());
    return dofs;
  };
  auto convert_limits = [&](const BoneDef& bone) {
    std::vector<AsfBoneLimit> out = bone.limits;
    for (size_t i = 0; i < out.size(); ++i) {
      if (is_rotation(bone.dofs[i])) {
        out[i].min *= angle_scale;
        out[i].max *= angle_scale;
      }
    }
    return out;
  };

  AsfSkeleton result;
  result.angles_in_degrees = degrees_;
  Skeleton& skeleton = result.skeleton;
  skeleton.name = name_;
  skeleton.metres_per_unit = kMetresPerInch / length_unit_;

  int column = 0;
  auto add_joint = [&](Joint joint) {
    joint.first_channel = column;
    column += static_cast<int>(joint.channels.size());
    skeleton.joints.push_back(std::move(joint));
    return skeleton.num_joints() - 1;
  };

  Joint root;
  root.name = "root";
  root.offset = root_position_;
  root.axis = fixed_axes_rotation(root_orientation_ * angle_scale, root_axis_order_);
  root.channels = to_channels(root_order_);
  add_joint(std::move(root));
  result.limits.emplace_back();

  // Depth-first from the root, children in :hierarchy order. Stack entries: (bone, parent joint).
  std::vector<std::pair<int, int>> stack;
  for (auto it = root_children_.rbegin(); it != root_children_.rend(); ++it) {
    stack.emplace_back(*it, 0);
  }
  std::vector<bool> placed(bones_.size(), false);
  while (!stack.empty()) {
    const auto [b, parent_joint] = stack.back();
    stack.pop_back();
    const BoneDef& bone = bones_[b];
    placed[b] = true;
    Joint joint;
    joint.name = bone.name;
    joint.parent = parent_joint;
    if (bone.parent >= 0) joint.offset = bones_[bone.parent].direction * bones_[bone.parent].length;
    joint.axis = fixed_axes_rotation(bone.axis_angles * angle_scale, bone.axis_order);
    joint.channels = to_channels(bone.dofs);
    const int index = add_joint(std::move(joint));
    result.limits.push_back(convert_limits(bone));
    if (bone.children.empty()) {
      Joint tip;
      tip.name = bone.name + "_end";
      tip.parent = index;
      tip.offset = bone.direction * bone.length;
      tip.end_site = true;
      add_joint(std::move(tip));
      result.limits.emplace_back();
    }
    for (auto it = bone.children.rbegin(); it != bone.children.rend(); ++it) {
      stack.emplace_back(*it, index);
    }
  }
  for (size_t b = 0; b < bones_.size(); ++b) {
    if (!placed[b]) {
      return error(bones_[b].name_line, "bone " + quote_token(bones_[b].name) +
                                            " is not connected to the root in :hierarchy");
    }
  }
  MOTIONDB_TRY_STATUS(skeleton.validate(source_));
  return result;
}

}  // namespace

Result<AsfSkeleton> parse_asf(std::string_view text, std::string_view source_name,
                              const AsfLimits& limits) {
  return guarded(source_name, [&] { return AsfParser(text, source_name, limits).run(); });
}

Result<AsfSkeleton> read_asf(const std::filesystem::path& path, const AsfLimits& limits) {
  return guarded(path.string(), [&]() -> Result<AsfSkeleton> {
    MOTIONDB_TRY(const std::string text, read_text(path));
    return parse_asf(text, path.string(), limits);
  });
}

}  // namespace motiondb
