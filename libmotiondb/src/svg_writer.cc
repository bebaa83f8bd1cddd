#include "svg_writer.h"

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

}  // namespace motiondb::svg_writer
