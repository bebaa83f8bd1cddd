#include "cli/command.h"

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <iostream>
#include <sstream>

#include "motiondb/asf_amc.h"
#include "motiondb/bvh.h"

namespace motiondb::cli {

namespace po = boost::program_options;

bool parse_command_line(const std::vector<std::string>& args, const std::string& usage,
                        const po::options_description& options,
                        const po::positional_options_description* positional, po::variables_map* vm,
                        int* exit_code, const po::options_description* hidden) {
  try {
    po::options_description all;
    all.add(options);
    if (hidden != nullptr) all.add(*hidden);
    po::command_line_parser parser(args);
    parser.options(all);
    if (positional != nullptr) parser.positional(*positional);
    po::store(parser.run(), *vm);
    if (vm->count("help") != 0) {
      std::cout << usage << "\n\n" << options << "\n";
      *exit_code = kExitOk;
      return false;
    }
    po::notify(*vm);
  } catch (const po::error& e) {
    *exit_code = usage_error(e.what(), usage, options);
    return false;
  }
  return true;
}

int usage_error(const std::string& message, const std::string& usage,
                const po::options_description& options) {
  std::cerr << "motiondb: " << message << "\n\n" << usage << "\n\n" << options << "\n";
  return kExitUsage;
}

int usage_error(const std::string& message) {
  std::cerr << "motiondb: " << message << "\n";
  return kExitUsage;
}

bool given(const po::variables_map& vm, const char* name) {
  return vm.count(name) != 0 && !vm[name].defaulted();
}

int report(const Error& error) {
  std::cerr << "motiondb: " << error.to_string() << "\n";
  return kExitFailure;
}

Progress::Progress(std::string label, std::size_t total)
    : label_(std::move(label)), total_(total), enabled_(isatty(STDERR_FILENO) == 1) {}

Progress::~Progress() { finish(); }

void Progress::update(std::size_t done, const std::string& item) {
  if (!enabled_ || total_ == 0) return;
  constexpr int kWidth = 30;
  const int filled = static_cast<int>(kWidth * done / total_);
  std::ostringstream line;
  line << '\r' << label_ << " [" << std::string(filled, '#') << std::string(kWidth - filled, ' ')
       << "] " << done << '/' << total_;
  if (!item.empty()) line << ' ' << item.substr(0, 40);
  line << "\x1b[K";
  std::cerr << line.str() << std::flush;
}

void Progress::clear() {
  if (enabled_ && !finished_) std::cerr << "\r\x1b[K" << std::flush;
}

void Progress::finish() {
  if (!enabled_ || finished_) return;
  finished_ = true;
  std::cerr << "\r\x1b[K" << std::flush;
}

std::vector<std::string> split_list(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) {
    if (!item.empty()) out.push_back(item);
  }
  return out;
}

std::string number_list_text(const std::vector<double>& values) {
  std::ostringstream out;
  for (size_t i = 0; i < values.size(); ++i) out << (i ? "," : "") << values[i];
  return out.str();
}

Result<std::vector<double>> parse_number_list(const std::string& text, const std::string& flag) {
  std::vector<double> out;
  for (const std::string& item : split_list(text)) {
    std::size_t used = 0;
    double value = 0;
    try {
      value = std::stod(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != item.size() || !std::isfinite(value)) {
      return Error(ErrorCode::kInvalidInput, flag, "not a number: '" + item + "'");
    }
    out.push_back(value);
  }
  if (out.empty()) return Error(ErrorCode::kInvalidInput, flag, "no values");
  return out;
}

Result<Motion> read_motion_file(const std::string& path, const std::string& skeleton) {
  if (!skeleton.empty()) {
    MOTIONDB_TRY(const AsfSkeleton asf, read_asf(skeleton));
    return read_amc(path, asf);
  }
  return read_bvh(path);
}

}  // namespace motiondb::cli
