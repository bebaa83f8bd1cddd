#include "motiondb/eval/plot.h"

#include <algorithm>
#include <catch2/catch.hpp>
#include <regex>

namespace motiondb {
namespace {

TEST_CASE("segmentation_svg draws one band per segment and both signals", "[plot]") {
  WristSignals signals;
  for (int t = 0; t < 50; ++t) {
    signals.distance.push_back(0.01 * t);
    signals.speed.push_back(t < 25 ? 0.02 * t : 0.02 * (50 - t));
  }
  std::vector<Segment> segments(3);
  segments[0].first_frame = 0, segments[0].last_frame = 19, segments[0].phase = Phase::kP1;
  segments[1].first_frame = 20, segments[1].last_frame = 34, segments[1].phase = Phase::kP2;
  segments[2].first_frame = 35, segments[2].last_frame = 49, segments[2].phase = Phase::kP3;
  const std::string svg = segmentation_svg(signals, segments, 1.0 / 30, "take <1> & \"right\"");
  CHECK(svg.rfind("<?xml", 0) == 0);
  CHECK(svg.find("</svg>") != std::string::npos);
  const std::regex band(
      "<rect class=\"band\" data-phase=\"(P[1-5])\" data-first=\"(\\d+)\" data-last=\"(\\d+)\"");
  std::vector<std::string> phases;
  for (auto it = std::sregex_iterator(svg.begin(), svg.end(), band); it != std::sregex_iterator();
       ++it) {
    phases.push_back((*it)[1]);
  }
  CHECK(phases == std::vector<std::string>{"P1", "P2", "P3"});
  CHECK(svg.find("class=\"speed\"") != std::string::npos);
  CHECK(svg.find("class=\"distance\"") != std::string::npos);
  CHECK(svg.find("take &lt;1&gt; &amp; &quot;right&quot;") != std::string::npos);
  // 50 points per polyline.
  const size_t start = svg.find("class=\"speed\"");
  const size_t points = svg.find("points=\"", start) + 8;
  const std::string list = svg.substr(points, svg.find('"', points) - points);
  CHECK(std::count(list.begin(), list.end(), ',') == 50);
  CHECK(svg.find("<title>P2 frames 20-34</title>") != std::string::npos);
}

TEST_CASE("segmentation_svg labels only the bands a label fits in", "[plot]") {
  WristSignals signals;
  for (int t = 0; t < 1000; ++t) {
    signals.distance.push_back(0.001 * t);
    signals.speed.push_back(1.0);
  }
  // 1000 frames over 880 px: the one-frame bands are under a pixel wide, the last is 500 frames.
  std::vector<Segment> segments;
  for (int t = 0; t < 500; ++t) {
    Segment s;
    s.first_frame = s.last_frame = t;
    s.phase = t % 2 ? Phase::kP1 : Phase::kP4;
    segments.push_back(s);
  }
  Segment wide;
  wide.first_frame = 500, wide.last_frame = 999, wide.phase = Phase::kP3;
  segments.push_back(wide);
  const std::string svg = segmentation_svg(signals, segments, 0.01, "dense");
  const std::regex label("<text class=\"phase\"[^>]*>(P[1-5])</text>");
  std::vector<std::string> labels;
  for (auto it = std::sregex_iterator(svg.begin(), svg.end(), label); it != std::sregex_iterator();
       ++it) {
    labels.push_back((*it)[1]);
  }
  CHECK(labels == std::vector<std::string>{"P3"});
  size_t bands = 0;
  for (size_t at = svg.find("class=\"band\""); at != std::string::npos;
       at = svg.find("class=\"band\"", at + 1)) {
    ++bands;
  }
  CHECK(bands == 501);
}

}  // namespace
}  // namespace motiondb
