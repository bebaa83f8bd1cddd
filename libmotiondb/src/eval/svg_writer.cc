#include "svg_writer.h"

#include <cmath>
#include <locale>

namespace motiondb::svg_writer {

std::string escape(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (const char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += (static_cast<unsigned char>(c) < 0x20 && c != '\t') ? '?' : c;
    }
  }
  return out;
}

std::ostringstream document_stream() {
  std::ostringstream out;
  out.imbue(std::locale::classic());
  out.precision(6);
  return out;
}

void open(std::ostream& out, double width, double height, int font_size) {
  out << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << width << "\" height=\"" << height
      << "\" viewBox=\"0 0 " << width << ' ' << height
      << "\" font-family=\"sans-serif\" font-size=\"" << font_size << "\">\n";
}

void white_background(std::ostream& out) {
  out << "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
}

void close(std::ostream& out) { out << "</svg>\n"; }

const char* phase_colour(Phase phase) {
  switch (phase) {
    case Phase::kP1:
      return "#fde0c5";
    case Phase::kP2:
      return "#facba6";
    case Phase::kP3:
      return "#e5e5e5";
    case Phase::kP4:
      return "#c9e4de";
    case Phase::kP5:
      return "#a8d5e2";
    case Phase::kMotion:
      return "#f6c6c6";
    case Phase::kHold:
      return "#dcdcf0";
  }
  return "#ffffff";
}

double px(double coordinate) {
  const double rounded = std::round(coordinate * 10.0) / 10.0;
  return rounded == 0 ? 0.0 : rounded;  // no "-0"
}

}  // namespace motiondb::svg_writer
