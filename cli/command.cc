#include "cli/command.h"

#include <unistd.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <sstream>
#include <string_view>

#include "motiondb/asf_amc.h"
#include "motiondb/bvh.h"

namespace motiondb::cli {

namespace po = boost::program_options;

bool parse_command_line(const std::vector<std::string>& args, const std::string& usage,
                        const po::options_description& options,
                        const po::positional_options_description* positional, po::variables_map* vm,
                        int* exit_code, const std::string& epilogue) {
  try {
    po::command_line_parser parser(args);
    parser.options(options);
    if (positional != nullptr) parser.positional(*positional);
    po::store(parser.run(), *vm);
    if (vm->count("help") != 0) {
      std::cout << usage << "\n\n" << options << "\n" << epilogue;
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
  std::string out;
  for (size_t i = 0; i < values.size(); ++i) out += (i ? "," : "") + shortest_number(values[i]);
  return out;
}

std::string shortest_number(double value) {
  char text[32];
  const auto [end, ec] = std::to_chars(text, text + sizeof text, value);
  return ec == std::errc() ? std::string(text, end) : std::to_string(value);
}

namespace {

// `value` with each comma-separated number in its shortest form; other text as it is.
std::string shortest_value(const std::string& value) {
  std::string out;
  for (const std::string& item : split_list(value)) {
    double number = 0;
    const auto [end, ec] = std::from_chars(item.data(), item.data() + item.size(), number);
    if (ec != std::errc() || end != item.data() + item.size()) return value;
    out += (out.empty() ? "" : ",") + shortest_number(number);
  }
  return value.empty() ? value : out;
}

}  // namespace

std::string wrap_text(const std::string& first, const std::string& text) {
  std::string out;
  std::string line = first;
  std::istringstream words(text);
  for (std::string word; words >> word;) {
    if (line.size() > first.size() && line.size() + 1 + word.size() > 80) {
      out += line + "\n";
      line = std::string(first.size(), ' ');
    }
    line += (line.size() > first.size() ? " " : "") + word;
  }
  return out + line + "\n";
}

std::string settings_help(const std::string& title, const std::string& settings) {
  std::string out = title;
  std::string line = " ";
  std::string_view rest = settings;
  while (!rest.empty()) {
    const std::size_t end = std::min(rest.find(';'), rest.size());
    const std::string item(rest.substr(0, end));
    rest.remove_prefix(std::min(end + 1, rest.size()));
    const std::size_t eq = item.find('=');
    const std::string text = eq == std::string::npos
                                 ? item
                                 : item.substr(0, eq + 1) + shortest_value(item.substr(eq + 1));
    if (line.size() + 1 + text.size() > 80) {
      out += "\n" + line;
      line = " ";
    }
    line += " " + text;
  }
  return out + "\n" + line + "\n";
}

po::typed_value<double>* number_value(double* target) {
  return po::value(target)->default_value(*target, shortest_number(*target));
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
