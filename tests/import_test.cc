#include "motiondb/import.h"

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <catch2/catch.hpp>
#include <chrono>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "motiondb/asf_amc.h"
#include "motiondb/bvh.h"
#include "motiondb/labels.h"
#include "motiondb/sha256.h"
#include "motiondb/store.h"
#include "test_util.h"

namespace {

namespace fs = std::filesystem;
using Catch::Contains;
using motiondb::ErrorCode;
using motiondb::ImportedTake;
using motiondb::ImportOptions;
using motiondb::ImportSession;
using motiondb::ImportStatus;
using motiondb::LabelPattern;
using motiondb::LabelTable;
using motiondb::Motion;
using motiondb::Store;
using motiondb::TakeId;

constexpr const char* kBandaiPattern = R"(^dataset-\d+_(.+?)_[^_]+_\d+\.bvh$)";

Store open_store(const fs::path& path) {
  auto store = Store::open(path);
  if (!store.ok()) FAIL(store.error().to_string());
  return std::move(store).value();
}

std::string dump(const Store& store) {
  auto text = store.dump();
  REQUIRE(text.ok());
  return text.value();
}

void write_file(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
  REQUIRE(out.good());
}

// A BVH file of a random motion on the test skeleton; returns its path.
fs::path write_take(const fs::path& dir, const std::string& name, std::uint32_t seed,
                    int frames = 40) {
  const Motion motion =
      motiondb::test::random_motion(motiondb::test::test_skeleton(), frames, seed);
  const fs::path path = dir / name;
  write_file(path, motiondb::write_bvh(motion));
  return path;
}

ImportedTake import_ok(Store& store, const fs::path& path, const ImportOptions& options,
                       ImportSession* session) {
  auto imported = motiondb::import_file(store, path, options, session);
  if (!imported.ok()) FAIL(imported.error().to_string());
  return imported.value();
}

void require_same_motion(const Motion& a, const Motion& b) {
  REQUIRE(a.skeleton.num_joints() == b.skeleton.num_joints());
  CHECK(a.skeleton.metres_per_unit == b.skeleton.metres_per_unit);
  for (int i = 0; i < a.skeleton.num_joints(); ++i) {
    const motiondb::Joint& x = a.skeleton.joints[static_cast<std::size_t>(i)];
    const motiondb::Joint& y = b.skeleton.joints[static_cast<std::size_t>(i)];
    INFO("joint " << i << " " << x.name);
    REQUIRE(x.name == y.name);
    REQUIRE(x.parent == y.parent);
    REQUIRE(x.offset == y.offset);
    REQUIRE(x.axis.coeffs() == y.axis.coeffs());
    REQUIRE(x.channels == y.channels);
    REQUIRE(x.first_channel == y.first_channel);
    REQUIRE(x.end_site == y.end_site);
  }
  CHECK(a.frame_time == b.frame_time);
  REQUIRE(a.channels.rows() == b.channels.rows());
  REQUIRE(a.channels.cols() == b.channels.cols());
  CHECK((a.channels.array() == b.channels.array()).all());
}

// A tiny Acclaim skeleton (one arm with a hand and fingers) and a three-frame motion.
constexpr const char* kTinyAsf = R"(:version 1.10
:name tiny
:units
  mass 1.0
  length 0.45
  angle deg
:root
  order TX TY TZ RX RY RZ
  axis XYZ
  position 0 0 0
  orientation 0 0 0
:bonedata
  begin
    id 1
    name rhumerus
    direction -1 0 0
    length 5
    axis 0 0 0 XYZ
    dof rx ry rz
  end
  begin
    id 2
    name rradius
    direction -1 0 0
    length 4
    axis 0 0 0 XYZ
    dof rx
  end
  begin
    id 3
    name rwrist
    direction -1 0 0
    length 1
    axis 0 0 0 XYZ
    dof ry
  end
:hierarchy
  begin
    root rhumerus
    rhumerus rradius
    rradius rwrist
  end
)";

constexpr const char* kTinyAmc = R"(:FULLY-SPECIFIED
:DEGREES
1
root 0 10 0 0 0 0
rhumerus 10 20 30
rradius 5
rwrist 1
2
root 0 10 1 0 0 0
rhumerus 11 21 31
rradius 6
rwrist 2
3
root 0 10 2 0 0 0
rhumerus 12 22 32
rradius 7
rwrist 3
)";

}  // namespace

// --- Labels -------------------------------------------------------------------------------------

TEST_CASE("parse_label_csv reads rows with header, comments, quotes and CRLF", "[import][labels]") {
  const std::string text =
      "\xEF\xBB\xBF"
      "File , Gesture\r\n"
      "# a comment\r\n"
      "\r\n"
      "  wave_01.bvh ,  wave  \r\n"
      "\"with, comma.bvh\",\"say \"\"hi\"\"\"\n"
      "   # indented comment\n"
      "sub/dir/take.bvh,bow";
  auto table = motiondb::parse_label_csv(text, "labels.csv");
  REQUIRE(table.ok());
  const auto& rows = table.value().rows;
  REQUIRE(rows.size() == 3);
  CHECK(rows[0].file == "wave_01.bvh");
  CHECK(rows[0].gesture == "wave");
  CHECK(rows[0].line == 4);
  CHECK(rows[1].file == "with, comma.bvh");
  CHECK(rows[1].gesture == "say \"hi\"");
  CHECK(rows[1].line == 5);
  CHECK(rows[2].file == "sub/dir/take.bvh");
  CHECK(rows[2].line == 7);
  CHECK(table.value().source == "labels.csv");
}

TEST_CASE("parse_label_csv: the header is optional and only skipped as the first row",
          "[import][labels]") {
  auto no_header = motiondb::parse_label_csv("a.bvh,wave\nb.bvh,bow\n", "l.csv");
  REQUIRE(no_header.ok());
  CHECK(no_header.value().rows.size() == 2);
  auto label_header = motiondb::parse_label_csv("file,label\na.bvh,wave\n", "l.csv");
  REQUIRE(label_header.ok());
  CHECK(label_header.value().rows.size() == 1);
  // A second "file,gesture" line is data (a file literally named "file").
  auto twice = motiondb::parse_label_csv("file,gesture\nfile,gesture\n", "l.csv");
  REQUIRE(twice.ok());
  REQUIRE(twice.value().rows.size() == 1);
  CHECK(twice.value().rows[0].file == "file");
}

TEST_CASE("malformed label CSVs give their expected errors", "[import][labels]") {
  const fs::path dir = motiondb::test::source_dir() / "bad_input" / "csv";
  std::vector<fs::path> fixtures;
  for (const auto& entry : fs::directory_iterator(dir)) {
    if (entry.path().extension() == ".csv") fixtures.push_back(entry.path());
  }
  std::sort(fixtures.begin(), fixtures.end());
  REQUIRE(fixtures.size() >= 8);
  for (const fs::path& fixture : fixtures) {
    INFO(fixture.filename().string());
    fs::path expected_path = fixture;
    expected_path.replace_extension(".expected");
    REQUIRE(fs::exists(expected_path));
    std::string expected = motiondb::test::read_file(expected_path);
    while (!expected.empty() && expected.back() == '\n') expected.pop_back();
    auto table =
        motiondb::parse_label_csv(motiondb::test::read_file(fixture), fixture.filename().string());
    REQUIRE_FALSE(table.ok());
    CHECK(table.error().code() == ErrorCode::kInvalidInput);
    CHECK(table.error().to_string() == expected);
  }
}

TEST_CASE("read_label_csv names the file and sets the base folder", "[import][labels]") {
  const fs::path dir = motiondb::test::temp_dir("labels_read");
  write_file(dir / "labels.csv", "file,gesture\nsub/a.bvh,wave\nb.bvh,bow\n");
  auto table = motiondb::read_label_csv(dir / "labels.csv");
  REQUIRE(table.ok());
  CHECK(table.value().base_dir == dir);
  CHECK(table.value().source == (dir / "labels.csv").string());

  auto missing = motiondb::read_label_csv(dir / "none.csv");
  REQUIRE_FALSE(missing.ok());
  CHECK(missing.error().code() == ErrorCode::kNotFound);
  CHECK(missing.error().where() == (dir / "none.csv").string());

  write_file(dir / "bad.csv", "a.bvh\n");
  auto bad = motiondb::read_label_csv(dir / "bad.csv");
  REQUIRE_FALSE(bad.ok());
  CHECK_THAT(bad.error().to_string(), Contains((dir / "bad.csv").string() + ":1: expected 2"));
}

TEST_CASE("LabelTable::find matches file names, and relative paths against the CSV's folder",
          "[import][labels]") {
  const fs::path dir = motiondb::test::temp_dir("labels_find");
  fs::create_directories(dir / "sub");
  write_file(dir / "labels.csv", "sub/a.bvh,wave\nb.bvh,bow\n");
  auto table = motiondb::read_label_csv(dir / "labels.csv");
  REQUIRE(table.ok());
  CHECK(table.value().find(dir / "sub" / "a.bvh") == std::optional<std::size_t>(0));
  CHECK(table.value().find(dir / "sub" / ".." / "sub" / "a.bvh") == std::optional<std::size_t>(0));
  CHECK_FALSE(table.value().find(dir / "a.bvh").has_value());  // a path row needs the path
  CHECK(table.value().find(dir / "elsewhere" / "b.bvh") == std::optional<std::size_t>(1));
  CHECK_FALSE(table.value().find(dir / "c.bvh").has_value());
}

TEST_CASE("LabelPattern extracts the Bandai gesture from the file name", "[import][labels]") {
  auto pattern = LabelPattern::compile(kBandaiPattern);
  REQUIRE(pattern.ok());
  CHECK(pattern.value().pattern() == kBandaiPattern);
  const std::pair<const char*, const char*> names[] = {
      {"dataset-2_wave-left-hand_normal_001.bvh", "wave-left-hand"},
      {"dataset-1_bow_not-confident_001.bvh", "bow"},
      {"dataset-2_raise-up-both-hands_youthful_004.bvh", "raise-up-both-hands"},
  };
  for (const auto& [name, label] : names) {
    auto match = pattern.value().match(name);
    REQUIRE(match.ok());
    CHECK(match.value() == std::optional<std::string>(label));
  }
  auto other = pattern.value().match("067_Speech_2_x_1_0.bvh");
  REQUIRE(other.ok());
  CHECK_FALSE(other.value().has_value());

  auto unanchored = LabelPattern::compile("_(\\w+)\\.bvh");
  REQUIRE(unanchored.ok());
  CHECK(unanchored.value().match("take_wave.bvh").value() == std::optional<std::string>("wave"));
  auto optional_group = LabelPattern::compile("^x(a*)\\.bvh$");
  REQUIRE(optional_group.ok());
  CHECK_FALSE(optional_group.value().match("x.bvh").value().has_value());  // empty capture
}

TEST_CASE("LabelPattern::compile refuses bad patterns", "[import][labels]") {
  auto malformed = LabelPattern::compile("^(unclosed");
  REQUIRE_FALSE(malformed.ok());
  CHECK(malformed.error().where() == "--label-pattern '^(unclosed'");
  CHECK_THAT(malformed.error().what(), Contains("malformed pattern"));
  auto none = LabelPattern::compile("^wave.*$");
  REQUIRE_FALSE(none.ok());
  CHECK_THAT(none.error().what(), Contains("exactly one capture group") && Contains("found 0"));
  auto two = LabelPattern::compile("^(a)_(b)$");
  REQUIRE_FALSE(two.ok());
  CHECK_THAT(two.error().what(), Contains("found 2"));
}

TEST_CASE("find_label and unused_label_rows", "[import][labels]") {
  ImportOptions options;
  CHECK_FALSE(motiondb::find_label(options, "a.bvh").value().has_value());
  auto table = motiondb::parse_label_csv("a.bvh,wave\nmissing.bvh,bow\n", "l.csv");
  REQUIRE(table.ok());
  options.labels = table.value();
  CHECK(motiondb::find_label(options, "/x/a.bvh").value() == std::optional<std::string>("wave"));
  CHECK_FALSE(motiondb::find_label(options, "/x/c.bvh").value().has_value());
  const auto unused = motiondb::unused_label_rows(table.value(), {"/x/a.bvh", "/x/c.bvh"});
  REQUIRE(unused.size() == 1);
  CHECK(unused[0] == "l.csv:2: 'missing.bvh' is not among the files to import");

  ImportOptions by_pattern;
  by_pattern.label_pattern = LabelPattern::compile(kBandaiPattern).value();
  CHECK(motiondb::find_label(by_pattern, "/d/dataset-2_wave-left-hand_normal_001.bvh").value() ==
        std::optional<std::string>("wave-left-hand"));
}

// --- Import ------------------------------------------------------------------------------------

TEST_CASE("import_file stores a BVH take that loads back equal to the parsed file", "[import]") {
  const fs::path dir = motiondb::test::temp_dir("import_one");
  const fs::path file = write_take(dir, "wave_01.bvh", 1);
  Store store = open_store(dir / "store.db");
  ImportSession session{"motiondb import test", 0};
  const ImportedTake take = import_ok(store, file, ImportOptions(), &session);
  CHECK(take.status == ImportStatus::kImported);
  CHECK(take.name == "wave_01");
  CHECK(take.format == "bvh");
  CHECK(take.frames == 40);
  CHECK(session.id > 0);
  CHECK(take.warnings.empty());  // no label source: no warning

  auto parsed = motiondb::read_bvh(file);
  REQUIRE(parsed.ok());
  CHECK(take.seconds == Approx(parsed.value().duration()));
  auto loaded = store.load_take(take.take_id);
  REQUIRE(loaded.ok());
  require_same_motion(loaded.value().motion, parsed.value());
  const motiondb::TakeRecord& record = loaded.value().record;
  CHECK(record.sha256 == motiondb::to_hex(motiondb::sha256(motiondb::test::read_file(file))));
  CHECK(record.source_path == fs::weakly_canonical(file).string());
  CHECK(record.session_id == session.id);
  CHECK_FALSE(record.gesture.has_value());
  CHECK(record.has_fingers == take.has_fingers);
  auto rig = motiondb::find_hand_rig(parsed.value().skeleton);
  REQUIRE(rig.ok());
  for (int j = 0; j < parsed.value().skeleton.num_joints(); ++j) {
    CHECK(loaded.value().rig.role(j) == rig.value().role(j));
  }

  // A second take of the same skeleton shares it; the session is reused.
  const ImportedTake second =
      import_ok(store, write_take(dir, "wave_02.bvh", 2), ImportOptions(), &session);
  CHECK(second.skeleton_id == take.skeleton_id);
  CHECK(second.take_id != take.take_id);
  CHECK(store.get_take(second.take_id).value().session_id == session.id);
}

TEST_CASE("re-importing the same bytes is skipped, --replace re-imports", "[import]") {
  const fs::path dir = motiondb::test::temp_dir("import_again");
  const fs::path file = write_take(dir, "a.bvh", 3);
  Store store = open_store(dir / "store.db");
  ImportSession session{"test", 0};
  const ImportedTake first = import_ok(store, file, ImportOptions(), &session);
  const std::string before = dump(store);

  // The same bytes under another name are the same take.
  fs::copy_file(file, dir / "copy.bvh");
  for (const fs::path& path : {file, dir / "copy.bvh"}) {
    const ImportedTake again = import_ok(store, path, ImportOptions(), &session);
    CHECK(again.status == ImportStatus::kSkipped);
    CHECK(again.take_id == first.take_id);
    CHECK(again.frames == first.frames);
  }
  CHECK(dump(store) == before);

  ImportOptions replace;
  replace.replace = true;
  auto labels = motiondb::parse_label_csv("a.bvh,wave\n", "l.csv");
  REQUIRE(labels.ok());
  replace.labels = labels.value();
  const ImportedTake replaced = import_ok(store, file, replace, &session);
  CHECK(replaced.status == ImportStatus::kReplaced);
  CHECK(replaced.replaced_take == first.take_id);
  CHECK(replaced.take_id > first.take_id);
  CHECK(replaced.gesture == std::optional<std::string>("wave"));
  auto takes = store.list_takes();
  REQUIRE(takes.ok());
  REQUIRE(takes.value().size() == 1);
  CHECK(takes.value()[0].id == replaced.take_id);
  CHECK(takes.value()[0].gesture == std::optional<std::string>("wave"));
  CHECK_FALSE(store.get_take(first.take_id).ok());
  CHECK(store.load_motion(replaced.take_id).ok());
}

TEST_CASE("a failing file leaves the store byte-for-byte unchanged", "[import]") {
  const fs::path dir = motiondb::test::temp_dir("import_fail");
  const fs::path good1 = write_take(dir, "good1.bvh", 4);
  const fs::path good2 = write_take(dir, "good2.bvh", 5);
  std::string text = motiondb::test::read_file(write_take(dir, "whole.bvh", 6));
  const fs::path truncated = dir / "truncated.bvh";
  write_file(truncated, text.substr(0, text.size() - 200));
  const fs::path garbage = dir / "garbage.bvh";
  write_file(garbage, "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0\n");
  write_file(dir / "notes.txt", "not a capture");
  write_file(dir / "skeleton.asf", kTinyAsf);
  write_file(dir / "orphan.amc", kTinyAmc);

  Store store = open_store(dir / "store.db");
  ImportSession session{"test", 0};

  SECTION("bad files among good ones") {
    const std::vector<fs::path> files = {good1,
                                         truncated,
                                         garbage,
                                         dir / "notes.txt",
                                         dir / "missing.bvh",
                                         dir / "skeleton.asf",
                                         dir / "orphan.amc",
                                         good2};
    std::vector<std::string> dumps;
    const motiondb::ImportReport report = motiondb::import_files(
        store, files, ImportOptions(), &session,
        [&](std::size_t, const motiondb::FileOutcome&) { dumps.push_back(dump(store)); });
    REQUIRE(report.files.size() == files.size());
    CHECK(report.imported == 2);
    CHECK(report.failed == 6);
    CHECK(report.skipped == 0);
    CHECK(report.frames == 80);
    for (std::size_t i = 1; i + 1 < files.size(); ++i) {
      INFO(files[i].filename().string());
      REQUIRE(report.files[i].error.has_value());
      CHECK(dumps[i] == dumps[0]);  // nothing changed since the last good file
    }
    CHECK(dumps.back() != dumps[0]);
    const auto error = [&](std::size_t i) { return report.files[i].error->to_string(); };
    CHECK_THAT(error(1), Contains(truncated.string() + ":"));
    CHECK_THAT(error(2), Contains(garbage.string() + ":"));
    CHECK_THAT(error(3), Contains("unsupported file type '.txt'"));
    CHECK(report.files[4].error->code() == ErrorCode::kNotFound);
    CHECK_THAT(error(5), Contains("an ASF file is a skeleton, not a take"));
    CHECK_THAT(error(6), Contains("pass the ASF file with --skeleton"));
  }
  SECTION("a bad first file in a new store leaves no session behind") {
    const std::string empty = dump(store);
    auto result = motiondb::import_file(store, truncated, ImportOptions(), &session);
    REQUIRE_FALSE(result.ok());
    CHECK(session.id == 0);
    CHECK(dump(store) == empty);
  }
  SECTION("an error in after_insert rolls back the take, its skeleton and the session") {
    const std::string empty = dump(store);
    ImportOptions options;
    int calls = 0;
    options.after_insert = [&](Store& s, TakeId take, const Motion& motion,
                               const motiondb::HandRig& rig) -> motiondb::Status {
      ++calls;
      // The hook sees the new take inside the transaction, and may write.
      auto loaded = s.load_motion(take);
      REQUIRE(loaded.ok());
      CHECK(loaded.value().num_frames() == motion.num_frames());
      CHECK(rig.arm(motiondb::Side::kRight).has_arm());
      REQUIRE(s.insert_import_session("written by the hook").ok());
      return motiondb::Error(ErrorCode::kInvalidInput, "segmentation", "injected failure");
    };
    auto result = motiondb::import_file(store, good1, options, &session);
    REQUIRE_FALSE(result.ok());
    CHECK(calls == 1);
    CHECK(result.error().where() == good1.string());
    CHECK_THAT(result.error().what(), Contains("segmentation: injected failure"));
    CHECK(session.id == 0);
    CHECK(dump(store) == empty);

    // After a good import, a failing one still changes nothing.
    REQUIRE(motiondb::import_file(store, good2, ImportOptions(), &session).ok());
    const std::string one = dump(store);
    REQUIRE_FALSE(motiondb::import_file(store, good1, options, &session).ok());
    CHECK(dump(store) == one);
    CHECK(session.id > 0);
  }
  SECTION("a rig override naming a missing joint") {
    const std::string empty = dump(store);
    ImportOptions options;
    auto overrides = motiondb::parse_rig_overrides("NoSuchJoint right.wrist\n", "rig.txt");
    REQUIRE(overrides.ok());
    options.rig_overrides = overrides.value();
    auto result = motiondb::import_file(store, good1, options, &session);
    REQUIRE_FALSE(result.ok());
    CHECK_THAT(result.error().to_string(), Contains("NoSuchJoint"));
    CHECK(dump(store) == empty);
  }
}

TEST_CASE("a process killed inside the import transaction leaves the store as it was", "[import]") {
  const fs::path dir = motiondb::test::temp_dir("import_killed");
  const fs::path first = write_take(dir, "first.bvh", 14);
  const fs::path second = write_take(dir, "second.bvh", 15, 400);
  const fs::path db = dir / "store.db";
  std::string before;
  {
    Store store = open_store(db);
    ImportSession session{"test", 0};
    import_ok(store, first, ImportOptions(), &session);
    before = dump(store);
  }  // no SQLite connection may cross fork()
  const pid_t child = fork();
  REQUIRE(child >= 0);
  if (child == 0) {
    auto store = Store::open(db);
    if (!store.ok()) std::_Exit(10);
    ImportOptions options;
    options.after_insert = [](Store&, TakeId, const Motion&, const motiondb::HandRig&) {
      std::_Exit(3);  // dies with the take, its channels and skeleton written but not committed
      return motiondb::Status();
    };
    ImportSession session{"killed", 0};
    (void)motiondb::import_file(store.value(), second, options, &session);
    std::_Exit(11);
  }
  int status = 0;
  REQUIRE(waitpid(child, &status, 0) == child);
  REQUIRE(WIFEXITED(status));
  REQUIRE(WEXITSTATUS(status) == 3);
  Store store = open_store(db);
  CHECK(dump(store) == before);
  ImportSession session{"test", 0};
  CHECK(import_ok(store, second, ImportOptions(), &session).status == ImportStatus::kImported);
}

TEST_CASE("after_insert runs once per imported take with the take's motion and rig", "[import]") {
  const fs::path dir = motiondb::test::temp_dir("import_hook");
  const fs::path file = write_take(dir, "hooked.bvh", 7);
  Store store = open_store(dir / "store.db");
  ImportSession session{"test", 0};
  ImportOptions options;
  std::vector<TakeId> seen;
  options.after_insert = [&](Store& s, TakeId take, const Motion& motion,
                             const motiondb::HandRig& rig) -> motiondb::Status {
    CHECK(s.in_transaction());
    CHECK(motion.num_frames() == 40);
    CHECK(rig.has_fingers());
    seen.push_back(take);
    return motiondb::Status();
  };
  const ImportedTake take = import_ok(store, file, options, &session);
  REQUIRE(seen == std::vector<TakeId>{take.take_id});
  CHECK_FALSE(store.in_transaction());
  import_ok(store, file, options, &session);  // skipped: no second call
  CHECK(seen.size() == 1);
}

TEST_CASE("labels from a CSV and from a pattern, unlabelled files and unused rows are reported",
          "[import]") {
  const fs::path dir = motiondb::test::temp_dir("import_labels");
  const std::vector<fs::path> files = {
      write_take(dir, "dataset-2_wave-left-hand_normal_001.bvh", 8, 10),
      write_take(dir, "dataset-1_bow_angry_001.bvh", 9, 10),
      write_take(dir, "067_Speech_2_x_1_0.bvh", 10, 10),
  };
  SECTION("pattern") {
    Store store = open_store(dir / "pattern.db");
    ImportSession session{"test", 0};
    ImportOptions options;
    options.label_pattern = LabelPattern::compile(kBandaiPattern).value();
    const auto report = motiondb::import_files(store, files, options, &session);
    REQUIRE(report.imported == 3);
    CHECK(report.files[0].take->gesture == std::optional<std::string>("wave-left-hand"));
    CHECK(report.files[1].take->gesture == std::optional<std::string>("bow"));
    CHECK_FALSE(report.files[2].take->gesture.has_value());
    CHECK(report.files[0].take->warnings.empty());
    REQUIRE(report.files[2].take->warnings.size() == 1);
    CHECK_THAT(report.files[2].take->warnings[0],
               Contains("067_Speech_2_x_1_0.bvh: no gesture label") &&
                   Contains("does not match --label-pattern"));
    auto summary = store.summary();
    REQUIRE(summary.ok());
    CHECK(summary.value().unlabelled_takes == 1);
    CHECK(summary.value().gestures.size() == 2);
  }
  SECTION("CSV") {
    write_file(dir / "labels.csv",
               "file,gesture\ndataset-1_bow_angry_001.bvh,bow\n"
               "067_Speech_2_x_1_0.bvh,speech\nnot_here.bvh,wave\n");
    Store store = open_store(dir / "csv.db");
    ImportSession session{"test", 0};
    ImportOptions options;
    options.labels = motiondb::read_label_csv(dir / "labels.csv").value();
    const auto report = motiondb::import_files(store, files, options, &session);
    REQUIRE(report.imported == 3);
    CHECK_FALSE(report.files[0].take->gesture.has_value());
    CHECK_THAT(report.files[0].take->warnings.at(0), Contains("not listed in"));
    CHECK(report.files[1].take->gesture == std::optional<std::string>("bow"));
    CHECK(report.files[2].take->gesture == std::optional<std::string>("speech"));
    REQUIRE(report.warnings.size() == 1);
    CHECK(report.warnings[0] ==
          (dir / "labels.csv").string() + ":4: 'not_here.bvh' is not among the files to import");
  }
}

TEST_CASE("names with quotes and SQL in them import and round-trip", "[import]") {
  const fs::path dir = motiondb::test::temp_dir("import_injection");
  const std::string name = "it's \"x\"; DROP TABLE take; --";
  const fs::path file = write_take(dir, name + ".bvh", 11, 5);
  write_file(dir / "labels.csv", "\"" + std::string("it's \"\"x\"\"; DROP TABLE take; --.bvh") +
                                     "\",\"'); DELETE FROM take; --\"\n");
  Store store = open_store(dir / "store.db");
  ImportSession session{"motiondb import '; DROP TABLE import_session; --", 0};
  ImportOptions options;
  options.labels = motiondb::read_label_csv(dir / "labels.csv").value();
  const ImportedTake take = import_ok(store, file, options, &session);
  CHECK(take.gesture == std::optional<std::string>("'); DELETE FROM take; --"));
  auto record = store.get_take(take.take_id);
  REQUIRE(record.ok());
  CHECK(record.value().name == name);
  CHECK(record.value().gesture == take.gesture);
  CHECK(store.list_takes().value().size() == 1);
}

TEST_CASE("import_file reads AMC takes with the ASF from the options", "[import]") {
  const fs::path dir = motiondb::test::temp_dir("import_amc");
  write_file(dir / "tiny.asf", kTinyAsf);
  write_file(dir / "tiny_01.amc", kTinyAmc);
  auto asf = motiondb::read_asf(dir / "tiny.asf");
  REQUIRE(asf.ok());
  ImportOptions options;
  options.asf = asf.value();
  options.asf_path = dir / "tiny.asf";
  options.amc_frame_time = 1.0 / 60.0;
  Store store = open_store(dir / "store.db");
  ImportSession session{"test", 0};
  const ImportedTake take = import_ok(store, dir / "tiny_01.amc", options, &session);
  CHECK(take.format == "amc");
  CHECK(take.frames == 3);
  auto record = store.get_take(take.take_id);
  REQUIRE(record.ok());
  CHECK(record.value().format == "amc");
  CHECK(record.value().frame_time == 1.0 / 60.0);
  CHECK(record.value().skeleton_source ==
        std::optional<std::string>(fs::weakly_canonical(dir / "tiny.asf").string()));
  auto parsed = motiondb::read_amc(dir / "tiny_01.amc", asf.value(), 1.0 / 60.0);
  REQUIRE(parsed.ok());
  auto loaded = store.load_motion(take.take_id);
  REQUIRE(loaded.ok());
  require_same_motion(loaded.value(), parsed.value());
  CHECK(loaded.value().skeleton.name == parsed.value().skeleton.name);
}

TEST_CASE("take_has_finger_motion needs finger joints whose rotations move", "[import]") {
  Motion motion = motiondb::test::random_motion(motiondb::test::test_skeleton(), 30, 12);
  auto rig = motiondb::find_hand_rig(motion.skeleton);
  REQUIRE(rig.ok());
  REQUIRE(rig.value().has_fingers());
  CHECK(motiondb::take_has_finger_motion(motion, rig.value()));

  // Freeze every finger channel to within the threshold.
  for (const motiondb::ArmRig& arm : rig.value().arms) {
    for (int j : arm.finger_joints()) {
      const motiondb::Joint& joint = motion.skeleton.joints[static_cast<std::size_t>(j)];
      for (std::size_t k = 0; k < joint.channels.size(); ++k) {
        auto column = motion.channels.col(joint.first_channel + static_cast<int>(k));
        for (Eigen::Index f = 0; f < column.size(); ++f) {
          column(f) = 0.3 + (f % 2 == 0 ? 0.0 : 0.99 * motiondb::kFingerMotionThreshold);
        }
      }
    }
  }
  CHECK_FALSE(motiondb::take_has_finger_motion(motion, rig.value()));
  const int first_finger = rig.value().arms[1].finger_joints().at(0);
  const int column = motion.skeleton.joints[static_cast<std::size_t>(first_finger)].first_channel;
  motion.channels(5, column) += 2 * motiondb::kFingerMotionThreshold;
  CHECK(motiondb::take_has_finger_motion(motion, rig.value()));
  CHECK_FALSE(motiondb::take_has_finger_motion(motion, motiondb::HandRig()));
}

TEST_CASE("read_rig_overrides reads and parses an override file", "[import]") {
  const fs::path dir = motiondb::test::temp_dir("import_overrides");
  write_file(dir / "rig.txt", "# map the spine as the left wrist\nSpine left.wrist\n");
  auto overrides = motiondb::read_rig_overrides(dir / "rig.txt");
  REQUIRE(overrides.ok());
  REQUIRE(overrides.value().assignments.size() == 1);
  CHECK(overrides.value().assignments[0].first == "Spine");
  auto missing = motiondb::read_rig_overrides(dir / "none.txt");
  REQUIRE_FALSE(missing.ok());
  CHECK(missing.error().code() == ErrorCode::kNotFound);
  CHECK(missing.error().where() == (dir / "none.txt").string());

  // Overrides reach the stored roles.
  const fs::path file = write_take(dir, "t.bvh", 13, 5);
  Store store = open_store(dir / "store.db");
  ImportSession session{"test", 0};
  ImportOptions options;
  options.rig_overrides = overrides.value();
  const ImportedTake take = import_ok(store, file, options, &session);
  auto loaded = store.load_take(take.take_id);
  REQUIRE(loaded.ok());
  const int spine = loaded.value().motion.skeleton.find("Spine");
  CHECK(loaded.value().rig.arm(motiondb::Side::kLeft).wrist == spine);
}

// --- Real captures ------------------------------------------------------------------------------

namespace {

// Takes per gesture label among the Bandai files ("dataset-N_<label>_..."), read from the names
// without the label regex; *bandai: how many Bandai files there are.
std::map<std::string, int> bandai_labels(const std::vector<fs::path>& bvh_files, int* bandai) {
  std::map<std::string, int> labels;
  for (const fs::path& file : bvh_files) {
    const std::string name = file.filename().string();
    if (name.rfind("dataset-", 0) != 0) continue;
    ++*bandai;
    const std::size_t first = name.find('_');
    const std::size_t second = name.find('_', first + 1);
    ++labels[name.substr(first + 1, second - first - 1)];
  }
  return labels;
}

}  // namespace

TEST_CASE("import every real BVH and AMC capture", "[import][realdata]") {
  const fs::path data = motiondb::test::data_dir();
  REQUIRE(fs::is_directory(data));
  std::vector<fs::path> bvh_files;
  std::vector<fs::path> amc_files;
  for (const auto& entry : fs::recursive_directory_iterator(data)) {
    if (entry.path().extension() == ".bvh") bvh_files.push_back(entry.path());
    if (entry.path().extension() == ".amc") amc_files.push_back(entry.path());
  }
  std::sort(bvh_files.begin(), bvh_files.end());
  std::sort(amc_files.begin(), amc_files.end());
  REQUIRE_FALSE(bvh_files.empty());
  REQUIRE_FALSE(amc_files.empty());
  const fs::path asf_path = data / "cmu_subject02" / "02.asf";
  auto asf = motiondb::read_asf(asf_path);
  REQUIRE(asf.ok());

  // Expected labels from the file names, computed independently of the regex.
  int bandai = 0;
  const std::map<std::string, int> expected_labels = bandai_labels(bvh_files, &bandai);
  REQUIRE(bandai > 0);

  const fs::path dir = motiondb::test::temp_dir("import_realdata");
  Store store = open_store(dir / "real.db");
  ImportSession session{"realdata test", 0};
  ImportOptions bvh_options;
  bvh_options.label_pattern = LabelPattern::compile(kBandaiPattern).value();
  ImportOptions amc_options;
  amc_options.asf = asf.value();
  amc_options.asf_path = asf_path;

  const auto start = std::chrono::steady_clock::now();
  const auto bvh_report = motiondb::import_files(store, bvh_files, bvh_options, &session);
  const auto amc_report = motiondb::import_files(store, amc_files, amc_options, &session);
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  for (const auto* report : {&bvh_report, &amc_report}) {
    for (const auto& outcome : report->files) {
      if (outcome.error.has_value()) FAIL_CHECK(outcome.error->to_string());
    }
  }
  CHECK(bvh_report.imported == static_cast<int>(bvh_files.size()));
  CHECK(amc_report.imported == static_cast<int>(amc_files.size()));
  std::uintmax_t bytes = 0;
  for (const auto& file : bvh_files) bytes += fs::file_size(file);
  for (const auto& file : amc_files) bytes += fs::file_size(file);
  std::cout << "realdata import: " << bvh_files.size() + amc_files.size() << " files, "
            << static_cast<double>(bytes) / 1e6 << " MB, " << bvh_report.frames + amc_report.frames
            << " frames in " << elapsed << " s (" << static_cast<double>(bytes) / 1e6 / elapsed
            << " MB/s)\n";

  auto summary = store.summary();
  REQUIRE(summary.ok());
  CHECK(summary.value().takes == static_cast<std::int64_t>(bvh_files.size() + amc_files.size()));
  CHECK(summary.value().unlabelled_takes ==
        static_cast<std::int64_t>(bvh_files.size() + amc_files.size()) - bandai);
  std::map<std::string, int> labels;
  for (const auto& gesture : summary.value().gestures) {
    labels[gesture.gesture] = static_cast<int>(gesture.takes);
  }
  CHECK(labels == expected_labels);
  REQUIRE(summary.value().formats.size() == 2);
  CHECK(summary.value().formats[0].takes == static_cast<std::int64_t>(amc_files.size()));
  CHECK(summary.value().formats[0].frames == amc_report.frames);
  CHECK(summary.value().formats[1].frames == bvh_report.frames);
  // One skeleton per capture set: Bandai 1 and 2 differ only if their structure does.
  CHECK(summary.value().skeletons.size() < bvh_files.size());
  const auto takes = store.list_takes();
  REQUIRE(takes.ok());
  std::set<std::string> with_fingers;
  for (const auto& take : takes.value()) {
    if (take.has_fingers) with_fingers.insert(fs::path(take.source_path).parent_path().filename());
  }
  CHECK(with_fingers.count("zeggs") == 1);
  CHECK(with_fingers.count("genea2023_twh") == 1);
  CHECK(with_fingers.count("bandai1_gestures") == 0);

  // Every take loads back equal to a fresh parse of its file.
  for (const auto& take : takes.value()) {
    INFO(take.source_path);
    auto loaded = store.load_motion(take.id);
    REQUIRE(loaded.ok());
    auto parsed = take.format == "bvh" ? motiondb::read_bvh(take.source_path)
                                       : motiondb::read_amc(take.source_path, asf.value());
    REQUIRE(parsed.ok());
    require_same_motion(loaded.value(), parsed.value());
  }

  // Importing everything again skips every file and changes nothing.
  const std::string before = dump(store);
  const auto again = motiondb::import_files(store, bvh_files, bvh_options, &session);
  CHECK(again.skipped == static_cast<int>(bvh_files.size()));
  CHECK(again.imported == 0);
  CHECK(dump(store) == before);
}
