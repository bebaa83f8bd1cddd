// query_batch (query.h): many body-only takes against one store, through one FingerFiller
// (finger_filler.h) that every worker thread shares: the model and indices are loaded once, each
// worker's calls borrow their own read-only connection, and the source takes synthesis loads are
// cached across inputs.
#include <algorithm>
#include <atomic>
#include <cctype>
#include <chrono>
#include <map>
#include <mutex>
#include <set>
#include <thread>

#include "motiondb/asf_amc.h"
#include "motiondb/bvh.h"
#include "motiondb/file_io.h"
#include "motiondb/finger_filler.h"
#include "motiondb/query.h"

namespace motiondb {

namespace fs = std::filesystem;

namespace {

std::string lower(std::string text) {
  std::transform(text.begin(), text.end(), text.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return text;
}

fs::path canonical_or_self(const fs::path& path) {
  std::error_code ec;
  const fs::path c = fs::weakly_canonical(path, ec);
  return ec ? path : c;
}

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

Result<Motion> read_input(const fs::path& path, const fs::path& skeleton) {
  if (lower(path.extension().string()) != ".amc") return read_bvh(path);
  if (skeleton.empty()) {
    return Error(ErrorCode::kInvalidInput, path.string(),
                 "an .amc take needs its ASF skeleton (--skeleton)");
  }
  MOTIONDB_TRY(const AsfSkeleton asf, read_asf(skeleton));
  return read_amc(path, asf);
}

Status synthesize_to(const FingerFiller& filler, const Motion& motion, const HandRig& rig,
                     const BatchQueryRequest& request, BatchItem* item, const fs::path& output) {
  MOTIONDB_TRY(const FilledMotion filled, filler.synthesize(motion, rig, item->result));
  AtomicWriteOptions write;
  write.private_temp = true;
  write.no_replace = !request.force;
  MOTIONDB_TRY_STATUS(save_bvh(filled.motion, output, write));
  item->output = output;
  item->output_joints = filled.motion.skeleton.num_joints();
  item->output_frames = filled.motion.num_frames();
  item->source_takes = filled.source_takes;
  return {};
}

Status run_input(const FingerFiller& filler, const BatchQueryRequest& request, BatchItem* item) {
  const fs::path output = request.outputs.empty() ? fs::path() : request.outputs[item->input];
  std::error_code ec;
  if (!output.empty() && !request.force && fs::exists(output, ec)) {
    return Error(ErrorCode::kInvalidInput, output.string(), "already exists; --force replaces it");
  }
  MOTIONDB_TRY(const Motion motion, read_input(item->path, request.skeleton));
  if (motion.num_frames() == 0) {
    return Error(ErrorCode::kInvalidInput, item->path.string(), "has no frames: nothing to query");
  }
  item->frame_time = motion.frame_time;
  MOTIONDB_TRY(const HandRig rig,
               query_rig(motion.skeleton, item->path.string(), request.rig_overrides));
  MOTIONDB_TRY(item->result, filler.query(motion, rig));
  if (!output.empty())
    MOTIONDB_TRY_STATUS(synthesize_to(filler, motion, rig, request, item, output));
  return {};
}

// Removes the private temporaries of `outputs` that a killed batch left (their writer is gone),
// and nothing else: a live writer's, and any other file, stay. Best effort.
void remove_abandoned_temporaries(const std::vector<fs::path>& outputs) {
  std::map<fs::path, std::set<std::string>> by_folder;
  for (const fs::path& output : outputs) {
    if (!output.empty()) by_folder[output.parent_path()].insert(output.filename().string());
  }
  for (const auto& [folder, names] : by_folder) {
    std::error_code ec;
    std::vector<fs::path> doomed;
    const fs::path listed = folder.empty() ? fs::path(".") : folder;
    for (fs::directory_iterator it(listed, ec), end; !ec && it != end; it.increment(ec)) {
      const std::optional<PrivateTempName> temp =
          parse_private_temp_name(it->path().filename().string());
      if (temp && names.count(temp->target) > 0 && !temp->writer_running()) {
        doomed.push_back(it->path());
      }
    }
    for (const fs::path& path : doomed) fs::remove(path, ec);
  }
}

}  // namespace

Result<std::vector<fs::path>> batch_output_paths(const std::vector<fs::path>& inputs,
                                                 const fs::path& out_dir) {
  std::set<fs::path> input_set;
  for (const fs::path& in : inputs) input_set.insert(canonical_or_self(in));
  std::map<fs::path, fs::path> by_output;
  std::vector<fs::path> out;
  for (const fs::path& in : inputs) {
    fs::path output = out_dir / in.stem();
    output += ".bvh";
    if (input_set.count(canonical_or_self(output)) > 0) {
      return Error(ErrorCode::kInvalidInput, output.string(),
                   "the output of " + in.string() + " would overwrite an input");
    }
    const auto [it, fresh] = by_output.emplace(canonical_or_self(output), in);
    if (!fresh) {
      return Error(ErrorCode::kInvalidInput, output.string(),
                   "both " + it->second.string() + " and " + in.string() + " would write it");
    }
    out.push_back(std::move(output));
  }
  return out;
}

Result<BatchSummary> query_batch(const BatchQueryRequest& request,
                                 const std::function<void(const BatchItem&)>& on_item,
                                 const std::function<void(const BatchProgress&)>& on_progress) {
  if (!request.outputs.empty() && request.outputs.size() != request.inputs.size()) {
    return Error(ErrorCode::kInvalidInput, "query_batch", "outputs must match the inputs");
  }
  const auto start = std::chrono::steady_clock::now();
  FillerOptions options;
  options.query = request.query;
  options.index_dir = request.index_dir;
  MOTIONDB_TRY(const FingerFiller filler, FingerFiller::open(request.db, options));
  remove_abandoned_temporaries(request.outputs);
  const std::size_t n = request.inputs.size();
  const auto threads = static_cast<std::size_t>(std::clamp<std::size_t>(
      static_cast<std::size_t>(std::max(request.threads, 1)), 1, std::max<std::size_t>(n, 1)));
  BatchSummary summary;
  summary.model_id = filler.model_id();
  summary.note = filler.note();
  summary.load_seconds = seconds_since(start);
  const auto query_start = std::chrono::steady_clock::now();

  std::mutex lock;
  std::vector<std::optional<BatchItem>> finished(n);
  std::size_t next_to_report = 0;
  std::atomic<std::size_t> next_input{0};
  const auto work = [&]() {
    for (std::size_t i = next_input++; i < n; i = next_input++) {
      BatchItem item;
      item.input = i;
      item.path = request.inputs[i];
      try {
        const Status status = run_input(filler, request, &item);
        if (!status.ok()) item.error = status.error();
      } catch (const std::bad_alloc&) {
        item.error = Error(ErrorCode::kLimitExceeded, item.path.string(), "out of memory");
      } catch (const std::exception& e) {  // a bug of ours or a library's: this input fails alone
        item.error = Error(ErrorCode::kInternal, item.path.string(),
                           std::string("internal error: ") + e.what());
      }
      const std::lock_guard<std::mutex> guard(lock);
      if (item.error) ++summary.failed;
      ++summary.done;
      summary.segments += static_cast<std::int64_t>(item.result.segments.size());
      finished[i] = std::move(item);
      for (; next_to_report < n && finished[next_to_report]; ++next_to_report) {
        if (on_item) on_item(*finished[next_to_report]);
        finished[next_to_report].reset();
      }
      if (on_progress) {
        on_progress(
            {summary.done, summary.failed, n, summary.segments, seconds_since(query_start)});
      }
    }
  };
  std::vector<std::thread> pool;
  for (std::size_t t = 1; t < threads; ++t) pool.emplace_back(work);
  work();
  for (std::thread& t : pool) t.join();
  summary.query_seconds = seconds_since(query_start);
  return summary;
}

}  // namespace motiondb
