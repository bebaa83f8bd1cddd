// Reads BVH files with assimp (aiProcess_ValidateDataStructure) and checks what it built.
//
//   check_bvh_assimp manifest.tsv    checks every file the manifest lists (see make_synth_bvh.cc)
//   check_bvh_assimp file.bvh        prints node, channel and key counts only
//
// Per file: one animation with one channel per joint (ROOT/JOINT), every channel with one
// rotation key per frame and one position key per frame (or a single one, for joints without
// position channels); the node tree has one node per joint and per End Site; and each probed joint,
// posed from the keys of its frame, lies where motiondb's own forward kinematics put it. Exit code
// 0 when all checks pass, 1 otherwise, 2 on usage errors.
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <algorithm>
#include <assimp/Importer.hpp>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

namespace {

struct Probe {
  std::string joint;
  int frame = 0;
  double x = 0, y = 0, z = 0;
};

struct Case {
  std::string file;
  int joints = 0;
  int end_sites = 0;
  int frames = 0;
  std::vector<Probe> probes;
};

std::vector<Case> read_manifest(const std::string& path) {
  std::vector<Case> cases;
  std::ifstream in(path);
  const std::string dir = path.substr(0, path.find_last_of('/') + 1);
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream fields(line);
    std::string kind;
    std::getline(fields, kind, '\t');
    if (kind == "bvh") {
      Case c;
      fields >> c.file >> c.joints >> c.end_sites >> c.frames;
      c.file = dir + c.file;
      cases.push_back(c);
    } else if (kind == "probe" && !cases.empty()) {
      Probe p;
      std::getline(fields, p.joint, '\t');
      fields >> p.frame >> p.x >> p.y >> p.z;
      cases.back().probes.push_back(p);
    }
  }
  return cases;
}

int count_nodes(const aiNode* node) {
  int count = 1;
  for (unsigned i = 0; i < node->mNumChildren; ++i) count += count_nodes(node->mChildren[i]);
  return count;
}

// World transform of `node` at key `frame`: each ancestor's local transform from its channel's
// keys (translation then rotation), or its node transform when it has no channel.
aiMatrix4x4 world_at(const aiNode* node, const std::map<std::string, const aiNodeAnim*>& channels,
                     int frame) {
  aiMatrix4x4 world;
  for (const aiNode* n = node; n != nullptr; n = n->mParent) {
    aiMatrix4x4 local = n->mTransformation;
    const auto found = channels.find(n->mName.C_Str());
    if (found != channels.end()) {
      const aiNodeAnim* anim = found->second;
      const unsigned p = std::min<unsigned>(frame, anim->mNumPositionKeys - 1);
      const unsigned r = std::min<unsigned>(frame, anim->mNumRotationKeys - 1);
      aiMatrix4x4 translation;
      aiMatrix4x4::Translation(anim->mPositionKeys[p].mValue, translation);
      local = translation * aiMatrix4x4(anim->mRotationKeys[r].mValue.GetMatrix());
    }
    world = local * world;
  }
  return world;
}

bool check_case(const Case& c) {
  Assimp::Importer importer;
  const aiScene* scene = importer.ReadFile(c.file, aiProcess_ValidateDataStructure);
  if (scene == nullptr) {
    std::printf("FAIL %s: %s\n", c.file.c_str(), importer.GetErrorString());
    return false;
  }
  std::vector<std::string> errors;
  const int nodes = count_nodes(scene->mRootNode);
  if (nodes != c.joints + c.end_sites) {
    errors.push_back(std::to_string(nodes) + " nodes, expected " + std::to_string(c.joints) +
                     " joints + " + std::to_string(c.end_sites) + " End Sites");
  }
  std::map<std::string, const aiNodeAnim*> channels;
  int bad_keys = 0;
  if (scene->mNumAnimations != 1) {
    errors.push_back(std::to_string(scene->mNumAnimations) + " animations, expected 1");
  } else {
    const aiAnimation* anim = scene->mAnimations[0];
    if (static_cast<int>(anim->mNumChannels) != c.joints) {
      errors.push_back(std::to_string(anim->mNumChannels) + " channels, expected " +
                       std::to_string(c.joints));
    }
    for (unsigned i = 0; i < anim->mNumChannels; ++i) {
      const aiNodeAnim* channel = anim->mChannels[i];
      channels[channel->mNodeName.C_Str()] = channel;
      // A joint without position channels gets a single position key (its offset).
      const int positions = static_cast<int>(channel->mNumPositionKeys);
      if ((positions != c.frames && positions != 1) ||
          static_cast<int>(channel->mNumRotationKeys) != c.frames) {
        ++bad_keys;
      }
    }
  }
  if (bad_keys > 0) {
    errors.push_back(std::to_string(bad_keys) + " channels without one key per frame (" +
                     std::to_string(c.frames) + ")");
  }
  double scale = 1.0, worst = 0.0;
  for (const Probe& p : c.probes) {
    scale = std::max({scale, std::abs(p.x), std::abs(p.y), std::abs(p.z)});
  }
  for (const Probe& p : c.probes) {
    const aiNode* node = scene->mRootNode->FindNode(p.joint.c_str());
    if (node == nullptr) {
      errors.push_back("no node " + p.joint);
      continue;
    }
    const aiMatrix4x4 world = world_at(node, channels, p.frame);
    worst = std::max(
        {worst, std::abs(world.a4 - p.x), std::abs(world.b4 - p.y), std::abs(world.c4 - p.z)});
  }
  if (worst > 1e-4 * scale) {
    errors.push_back("probe positions differ by up to " + std::to_string(worst));
  }
  std::printf("%s %s: %d nodes, %zu channels, %d frames, %zu probes, worst probe error %.3g\n",
              errors.empty() ? "OK" : "FAIL", c.file.c_str(), nodes, channels.size(), c.frames,
              c.probes.size(), worst);
  for (const std::string& e : errors) std::printf("  %s\n", e.c_str());
  return errors.empty();
}

int print_counts(const std::string& path) {
  Assimp::Importer importer;
  const aiScene* scene = importer.ReadFile(path, aiProcess_ValidateDataStructure);
  if (scene == nullptr) {
    std::printf("%s: %s\n", path.c_str(), importer.GetErrorString());
    return 1;
  }
  std::printf("%s: %d nodes", path.c_str(), count_nodes(scene->mRootNode));
  if (scene->mNumAnimations > 0) {
    const aiAnimation* anim = scene->mAnimations[0];
    std::printf(", %u channels, %u position / %u rotation keys on the first", anim->mNumChannels,
                anim->mNumChannels > 0 ? anim->mChannels[0]->mNumPositionKeys : 0,
                anim->mNumChannels > 0 ? anim->mChannels[0]->mNumRotationKeys : 0);
  }
  std::printf("\n");
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: check_bvh_assimp manifest.tsv|file.bvh\n");
    return 2;
  }
  const std::string arg = argv[1];
  if (arg.size() > 4 && arg.compare(arg.size() - 4, 4, ".bvh") == 0) return print_counts(arg);
  const std::vector<Case> cases = read_manifest(arg);
  if (cases.empty()) {
    std::printf("manifest %s lists no files\n", arg.c_str());
    return 1;
  }
  bool ok = true;
  for (const Case& c : cases) ok = check_case(c) && ok;
  std::printf("assimp: %zu files, %s\n", cases.size(), ok ? "all passed" : "FAILED");
  return ok ? 0 : 1;
}
