// The pipeline of doc/api.md ("The pipeline in five calls") with the installed library, as a
// downstream program would run it: consumer TAKES_DIR HELD_OUT.bvh STORE OUT.bvh imports every
// .bvh of TAKES_DIR (labelled by TAKES_DIR/labels.csv), trains the default model, builds the
// indices, queries HELD_OUT.bvh and writes it with synthesized fingers to OUT.bvh.
#include <algorithm>
#include <filesystem>
#include <iostream>
#include <vector>

#include "motiondb/analysis.h"
#include "motiondb/bvh.h"
#include "motiondb/finger_filler.h"
#include "motiondb/import.h"
#include "motiondb/indexing.h"
#include "motiondb/labels.h"
#include "motiondb/store.h"

namespace fs = std::filesystem;

namespace {

int fail(const motiondb::Error& error) {
  std::cerr << "consumer: " << error.to_string() << "\n";
  return 1;
}

// Steps 1-4: import, train, index. Returns the model id.
motiondb::Result<std::int64_t> build_store(const fs::path& takes_dir, const fs::path& path) {
  MOTIONDB_TRY(motiondb::Store store, motiondb::Store::open(path));
  motiondb::ImportOptions options;
  MOTIONDB_TRY(options.labels, motiondb::read_label_csv(takes_dir / "labels.csv"));
  options.after_insert = motiondb::segmenting_hook(motiondb::SegmentationOptions{});
  std::vector<fs::path> takes;
  for (const fs::directory_entry& entry : fs::directory_iterator(takes_dir)) {
    if (entry.path().extension() == ".bvh") takes.push_back(entry.path());
  }
  std::sort(takes.begin(), takes.end());
  motiondb::ImportSession session{"consumer", 0};
  const motiondb::ImportReport imported = motiondb::import_files(store, takes, options, &session);
  if (imported.failed > 0) {
    for (const motiondb::FileOutcome& file : imported.files) {
      if (file.error) return *file.error;
    }
  }
  MOTIONDB_TRY(const std::int64_t model,
               motiondb::train_store_model(store, motiondb::TrainOptions{}));
  MOTIONDB_TRY(const std::vector<motiondb::BuiltIndex> built,
               motiondb::build_store_indices(store, model, motiondb::default_index_dir(path),
                                             motiondb::IndexBuildOptions{}));
  std::cout << "imported " << imported.imported << " takes, model " << model << ", " << built.size()
            << " indices\n";
  return model;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 5) {
    std::cerr << "usage: consumer TAKES_DIR HELD_OUT.bvh STORE OUT.bvh\n";
    return 2;
  }
  const motiondb::Result<std::int64_t> model = build_store(argv[1], argv[3]);
  if (!model.ok()) return fail(model.error());

  // Step 5: one filler, a query and a fill.
  const motiondb::Result<motiondb::FingerFiller> filler = motiondb::FingerFiller::open(argv[3]);
  if (!filler.ok()) return fail(filler.error());
  const motiondb::Result<motiondb::Motion> body = motiondb::read_bvh(argv[2]);
  if (!body.ok()) return fail(body.error());
  const motiondb::Result<motiondb::QueryResult> matches = filler.value().query(body.value());
  if (!matches.ok()) return fail(matches.error());
  std::size_t matched = 0;
  for (const motiondb::QuerySegment& segment : matches.value().segments) {
    matched += segment.matches.empty() ? 0 : 1;
  }
  const motiondb::Result<motiondb::Motion> filled = filler.value().fill(body.value());
  if (!filled.ok()) return fail(filled.error());
  const motiondb::Status saved = motiondb::save_bvh(filled.value(), argv[4]);
  if (!saved.ok()) return fail(saved.error());
  std::cout << "query: " << matched << " of " << matches.value().segments.size()
            << " segments matched by model " << filler.value().model_id() << ", gesture vote "
            << matches.value().gesture_vote.value_or("-")
            << "\nfill: " << filled.value().skeleton.num_joints() << " joints, "
            << filled.value().num_frames() << " frames\n";
  return matched > 0 && filled.value().num_frames() == body.value().num_frames() ? 0 : 1;
}
