// Writes synthesized BVH files for the third-party consumer checks (check_bvh_blender.py,
// check_bvh_assimp.cc), plus OUT_DIR/manifest.tsv saying what each file must contain:
//   bvh <TAB> file <TAB> joints <TAB> end_sites <TAB> frames
//   probe <TAB> joint name <TAB> frame <TAB> x <TAB> y <TAB> z     (world position, file units)
// Probes (wrist and finger tips, first and middle frame) come from our own forward kinematics of
// the file as read back, so a consumer that reads the rotations differently fails.
//
// Usage: make_synth_bvh OUT_DIR [DATA_DIR]. Always writes a synthetic case (a Bandai-like
// finger-less skeleton given the test skeleton's fingers); with DATA_DIR/zeggs present also
// ZEGGS -> Bandai (attached fingers) and ZEGGS 70% -> 30% (mapped fingers), and where GENEA and
// CMU are there ZEGGS -> GENEA and ZEGGS -> CMU 02_01 (the query's own finger joints, paired by
// phalanx) and GENEA -> Bandai (GENEA's chains attached).
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "motiondb/asf_amc.h"
#include "motiondb/bvh.h"
#include "motiondb/hand_rig.h"
#include "motiondb/kinematics.h"
#include "motiondb/segmentation.h"
#include "motiondb/synthesis.h"
#include "test_util.h"

namespace motiondb {
namespace {

using Matches = std::array<std::vector<QuerySegmentMatches>, 2>;

struct Take {
  Motion motion;
  HandRig rig;
};

Skeleton bandai_like_skeleton() {
  Skeleton skeleton;
  skeleton.name = "bandai_like";
  int column = 0;
  const std::vector<ChannelType> six = {ChannelType::kXposition, ChannelType::kYposition,
                                        ChannelType::kZposition, ChannelType::kZrotation,
                                        ChannelType::kXrotation, ChannelType::kYrotation};
  auto add = [&](const std::string& name, int parent, Eigen::Vector3d offset, bool end) {
    Joint joint;
    joint.name = end ? "" : name;
    joint.parent = parent;
    joint.offset = offset;
    joint.end_site = end;
    if (!end) joint.channels = six;
    joint.first_channel = column;
    column += static_cast<int>(joint.channels.size());
    skeleton.joints.push_back(joint);
    return skeleton.num_joints() - 1;
  };
  const int root = add("joint_Root", -1, {0, 0, 0}, false);
  const int hips = add("Hips", root, {0, 94, 0}, false);
  const int spine = add("Spine", hips, {0, 16, 0}, false);
  const int chest = add("Chest", spine, {0, 9, 0}, false);
  add("", add("Head", add("Neck", chest, {0, 16, 0}, false), {0, 6, 0}, false), {0, 10, 0}, true);
  for (const std::string s : {"L", "R"}) {
    const double sign = s == "L" ? 1.0 : -1.0;
    const int shoulder = add("Shoulder_" + s, chest, {sign * 5, 13, 0}, false);
    const int upper = add("UpperArm_" + s, shoulder, {sign * 5, 0, 0}, false);
    const int lower = add("LowerArm_" + s, upper, {sign * 24, 0, 0}, false);
    add("", add("Hand_" + s, lower, {sign * 22, 0, 0}, false), {0, 0, 0}, true);
  }
  return skeleton;
}

Result<std::vector<Segment>> segments_of(const Motion& motion, const HandRig& rig, Side side) {
  const PoseTrack poses = root_relative(forward_kinematics(motion));
  MOTIONDB_TRY(const HandTrack track, extract_hand_track(motion, poses, rig, side));
  return segment_hand(track, SegmentationOptions{});
}

// Per query segment, up to three source segments of the same phase (distances 1, 1.5, 2).
Result<Matches> match_by_phase(const Take& query, const Take& source, std::int64_t take_id) {
  Matches matches;
  for (Side side : {Side::kLeft, Side::kRight}) {
    MOTIONDB_TRY(const std::vector<Segment> wanted, segments_of(query.motion, query.rig, side));
    MOTIONDB_TRY(const std::vector<Segment> have, segments_of(source.motion, source.rig, side));
    for (size_t i = 0; i < wanted.size(); ++i) {
      QuerySegmentMatches m;
      m.segment = wanted[i];
      std::vector<const Segment*> same;
      for (const Segment& s : have) {
        if (s.phase == wanted[i].phase) same.push_back(&s);
      }
      if (same.empty()) {
        for (const Segment& s : have) same.push_back(&s);
      }
      for (size_t k = 0; k < 3 && k < same.size(); ++k) {
        const Segment& s = *same[(i * 3 + k * 7) % same.size()];
        FingerCandidate c;
        c.take_id = take_id;
        c.hand = side;
        c.first_frame = s.first_frame;
        c.last_frame = s.last_frame;
        c.distance = 1.0 + 0.5 * static_cast<double>(k);
        m.candidates.push_back(c);
      }
      matches[static_cast<int>(side)].push_back(m);
    }
  }
  return matches;
}

Motion frames_of(const Motion& motion, int first, int count) {
  Motion out;
  out.skeleton = motion.skeleton;
  out.frame_time = motion.frame_time;
  out.channels = motion.channels.middleRows(first, count);
  return out;
}

Result<Take> read_take(const std::filesystem::path& path) {
  MOTIONDB_TRY(Motion motion, read_bvh(path));
  MOTIONDB_TRY(HandRig rig, find_hand_rig(motion.skeleton));
  return Take{std::move(motion), std::move(rig)};
}

// Saves the motion, reads it back and appends its manifest lines.
Status write_case(const std::filesystem::path& dir, const std::string& file, const Motion& motion,
                  std::string* manifest) {
  const std::filesystem::path path = dir / file;
  MOTIONDB_TRY_STATUS(save_bvh(motion, path));
  MOTIONDB_TRY(const Motion back, read_bvh(path));
  MOTIONDB_TRY(const HandRig rig, find_hand_rig(back.skeleton));
  int joints = 0, end_sites = 0;
  for (const Joint& joint : back.skeleton.joints) (joint.end_site ? end_sites : joints)++;
  *manifest += "bvh\t" + file + "\t" + std::to_string(joints) + "\t" + std::to_string(end_sites) +
               "\t" + std::to_string(back.num_frames()) + "\n";
  const PoseTrack poses = forward_kinematics(back);
  for (int frame : {0, back.num_frames() / 2}) {
    for (int s = 0; s < 2; ++s) {
      const ArmRig& arm = rig.arms[s];
      std::vector<int> probes = {arm.wrist};
      for (const std::vector<int>& chain : arm.fingers) {
        if (!chain.empty()) probes.push_back(chain.back());
      }
      for (int joint : probes) {
        if (joint < 0) continue;
        const Eigen::Vector3d p = poses.position(frame, joint);
        char line[512];
        std::snprintf(line, sizeof(line), "probe\t%s\t%d\t%.6f\t%.6f\t%.6f\n",
                      back.skeleton.joints[joint].name.c_str(), frame, p.x(), p.y(), p.z());
        *manifest += line;
      }
    }
  }
  std::printf("wrote %s: %d joints, %d end sites, %d frames\n", path.string().c_str(), joints,
              end_sites, back.num_frames());
  return {};
}

// The synthetic case: a finger-less query given the test skeleton's fingers.
Status write_synthetic_case(const std::filesystem::path& out_dir, std::string* manifest) {
  Take query;
  query.motion = test::random_motion(bandai_like_skeleton(), 45, 21);
  MOTIONDB_TRY(query.rig, find_hand_rig(query.motion.skeleton));
  Take source;
  source.motion = test::random_motion(test::test_skeleton(), 90, 22);
  MOTIONDB_TRY(source.rig, find_hand_rig(source.motion.skeleton));
  Matches matches;
  for (Side side : {Side::kLeft, Side::kRight}) {
    for (int i = 0; i < 3; ++i) {
      QuerySegmentMatches m;
      m.segment.hand = side;
      m.segment.first_frame = 15 * i;
      m.segment.last_frame = 15 * i + 14;
      FingerCandidate c;
      c.take_id = 1;
      c.hand = side;
      c.first_frame = 25 * i;
      c.last_frame = 25 * i + 30;
      m.candidates.push_back(c);
      matches[static_cast<int>(side)].push_back(m);
    }
  }
  auto sources = [&](std::int64_t) -> Result<FingerSource> {
    return FingerSource{&source.motion, &source.rig};
  };
  MOTIONDB_TRY(const SynthesisResult out,
               synthesize_fingers(query.motion, query.rig, matches, sources, without_recentring()));
  MOTIONDB_TRY_STATUS(write_case(out_dir, "synthetic_attached.bvh", out.motion, manifest));
  return {};
}

Status run(const std::filesystem::path& out_dir, const std::filesystem::path& data_dir) {
  std::error_code error;
  std::filesystem::create_directories(out_dir, error);
  if (error) return Error(ErrorCode::kIoError, out_dir.string(), error.message());
  std::string manifest;

  MOTIONDB_TRY_STATUS(write_synthetic_case(out_dir, &manifest));

  const std::filesystem::path zeggs_path = data_dir / "zeggs" / "067_Speech_2_x_1_0.bvh";
  const std::filesystem::path bandai_path =
      data_dir / "bandai2_gestures" / "dataset-2_wave-right-hand_normal_001.bvh";
  if (std::filesystem::exists(zeggs_path) && std::filesystem::exists(bandai_path)) {
    MOTIONDB_TRY(const Take zeggs, read_take(zeggs_path));
    MOTIONDB_TRY(const Take bandai, read_take(bandai_path));
    auto from = [](const Take& take) {
      return [&take](std::int64_t) -> Result<FingerSource> {
        return FingerSource{&take.motion, &take.rig};
      };
    };
    MOTIONDB_TRY(const Matches to_bandai, match_by_phase(bandai, zeggs, 1));
    MOTIONDB_TRY(const SynthesisResult attached,
                 synthesize_fingers(bandai.motion, bandai.rig, to_bandai, from(zeggs),
                                    without_recentring()));
    MOTIONDB_TRY_STATUS(write_case(out_dir, "zeggs_to_bandai.bvh", attached.motion, &manifest));

    const int frames = zeggs.motion.num_frames();
    const int split = frames * 7 / 10;
    const Take source{frames_of(zeggs.motion, 0, split), zeggs.rig};
    const Take query{frames_of(zeggs.motion, split, frames - split), zeggs.rig};
    MOTIONDB_TRY(const Matches to_query, match_by_phase(query, source, 1));
    MOTIONDB_TRY(
        const SynthesisResult mapped,
        synthesize_fingers(query.motion, query.rig, to_query, from(source), without_recentring()));
    MOTIONDB_TRY_STATUS(write_case(out_dir, "zeggs_70_30.bvh", mapped.motion, &manifest));

    // Cross-rig: a query with its own finger joints (GENEA; CMU's ASF/AMC thumb and mitten),
    // written by phalanx from ZEGGS; and GENEA's chains attached to finger-less Bandai.
    const std::filesystem::path genea_path = data_dir / "genea2023_twh" / "sample1.bvh";
    if (std::filesystem::exists(genea_path)) {
      MOTIONDB_TRY(const Take genea, read_take(genea_path));
      MOTIONDB_TRY(const Matches to_genea, match_by_phase(genea, zeggs, 1));
      MOTIONDB_TRY(
          const SynthesisResult mapped_genea,
          synthesize_fingers(genea.motion, genea.rig, to_genea, from(zeggs), without_recentring()));
      MOTIONDB_TRY_STATUS(
          write_case(out_dir, "zeggs_to_genea.bvh", mapped_genea.motion, &manifest));
      MOTIONDB_TRY(const Matches genea_to_bandai, match_by_phase(bandai, genea, 1));
      MOTIONDB_TRY(const SynthesisResult attached_genea,
                   synthesize_fingers(bandai.motion, bandai.rig, genea_to_bandai, from(genea),
                                      without_recentring()));
      MOTIONDB_TRY_STATUS(
          write_case(out_dir, "genea_to_bandai.bvh", attached_genea.motion, &manifest));
    }
    const std::filesystem::path asf_path = data_dir / "cmu_subject02" / "02.asf";
    if (std::filesystem::exists(asf_path)) {
      MOTIONDB_TRY(const AsfSkeleton asf, read_asf(asf_path));
      MOTIONDB_TRY(Motion cmu_motion, read_amc(data_dir / "cmu_subject02" / "02_01.amc", asf));
      MOTIONDB_TRY(HandRig cmu_rig, find_hand_rig(cmu_motion.skeleton));
      const Take cmu{std::move(cmu_motion), std::move(cmu_rig)};
      MOTIONDB_TRY(const Matches to_cmu, match_by_phase(cmu, zeggs, 1));
      MOTIONDB_TRY(
          const SynthesisResult mapped_cmu,
          synthesize_fingers(cmu.motion, cmu.rig, to_cmu, from(zeggs), without_recentring()));
      MOTIONDB_TRY_STATUS(write_case(out_dir, "zeggs_to_cmu.bvh", mapped_cmu.motion, &manifest));
    }
  } else {
    std::printf("real captures not found under %s: synthetic case only\n",
                data_dir.string().c_str());
  }

  std::ofstream out(out_dir / "manifest.tsv", std::ios::binary);
  out << manifest;
  out.close();
  if (!out) return Error(ErrorCode::kIoError, (out_dir / "manifest.tsv").string(), "write failed");
  return {};
}

}  // namespace
}  // namespace motiondb

int main(int argc, char** argv) {
  if (argc < 2 || argc > 3) {
    std::fprintf(stderr, "usage: make_synth_bvh OUT_DIR [DATA_DIR]\n");
    return 2;
  }
  const std::filesystem::path data_dir = argc == 3 ? argv[2] : "";
  const motiondb::Status status = motiondb::run(argv[1], data_dir);
  if (!status.ok()) {
    std::fprintf(stderr, "%s\n", status.error().to_string().c_str());
    return 1;
  }
  return 0;
}
