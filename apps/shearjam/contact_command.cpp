// `shearjam contact --batch`: pair contacts from standard input, one JSON object per line.
//
// Input line: SHAPE_I A_I B_I X_I Y_I THETA_I SHAPE_J A_J B_J X_J Y_J THETA_J
// (SHAPE: disc, ellipse or spherocylinder; A, B axis lengths, a disc has A = B = diameter; THETA in
// radians from the x axis). Blank lines and lines starting with '#' are skipped.
#include <boost/program_options.hpp>
#include <iostream>
#include <nlohmann/json.hpp>
#include <shearjam/geometry/contact.hpp>
#include <sstream>
#include <string>
#include <variant>

#include "commands.hpp"

namespace shearjam::app {
namespace {

using AnyShape = std::variant<Disc, Ellipse, Spherocylinder>;

struct ParsedBody {
  AnyShape shape;
  Pose pose;
};

std::string check_axes(const std::string& kind, double a, double b) {
  if (!(a > 0.0) || !(b > 0.0) || !std::isfinite(a) || !std::isfinite(b))
    return "axis lengths A and B must be finite and > 0";
  if (kind == "disc" && a != b) return "a disc needs A = B (its diameter)";
  if (kind != "disc" && b > a) return "the width B must not exceed the length A (A >= B > 0)";
  return {};
}

bool parse_body(std::istringstream& in, ParsedBody& body, std::string& error) {
  std::string kind;
  double a, b, x, y, theta;
  if (!(in >> kind >> a >> b >> x >> y >> theta)) {
    error = "expected SHAPE A B X Y THETA for each of the two bodies";
    return false;
  }
  if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(theta)) {
    error = "X, Y and THETA must be finite numbers";
    return false;
  }
  if (kind != "disc" && kind != "ellipse" && kind != "spherocylinder") {
    error = "unknown SHAPE '" + kind + "' (allowed: disc, ellipse, spherocylinder)";
    return false;
  }
  if (error = check_axes(kind, a, b); !error.empty()) return false;
  body.pose = Pose{Vec2{x, y}, theta};
  if (kind == "disc") body.shape = Disc(a);
  if (kind == "ellipse") body.shape = Ellipse(a, b);
  if (kind == "spherocylinder") body.shape = Spherocylinder(a, b);
  return true;
}

nlohmann::json radius_json(double r) {
  return std::isfinite(r) ? nlohmann::json(r) : nlohmann::json(nullptr);
}
nlohmann::json vec_json(const Vec2& v) { return nlohmann::json::array({v.x(), v.y()}); }

}  // namespace

nlohmann::ordered_json contact_json(const ContactGeometry& g) {
  nlohmann::ordered_json out;
  out["signed_distance"] = g.signed_distance;
  out["normal"] = vec_json(g.normal);
  out["contact_point"] = vec_json(g.contact_point);
  out["point_i"] = vec_json(g.point_i);
  out["point_j"] = vec_json(g.point_j);
  out["radius_of_curvature_i"] = radius_json(g.radius_i);
  out["radius_of_curvature_j"] = radius_json(g.radius_j);
  return out;
}

int contact_command(const std::vector<std::string>& args) {
  namespace po = boost::program_options;
  po::options_description opts(
      "Usage: shearjam contact --batch < pairs.txt\n\n"
      "Reads lines 'SHAPE_I A_I B_I X_I Y_I THETA_I SHAPE_J A_J B_J X_J Y_J THETA_J' and writes\n"
      "one JSON object per line: signed_distance (gap > 0, minus the overlap < 0), normal (from i\n"
      "to j), contact_point, point_i, point_j, radius_of_curvature_i/j (null on a flat flank).\n\n"
      "Options");
  opts.add_options()("help,h", "show this help")("batch", "read pairs from standard input");
  po::variables_map vm;
  try {
    po::store(po::command_line_parser(args).options(opts).run(), vm);
    po::notify(vm);
  } catch (const po::error& e) {
    std::cerr << "shearjam contact: " << e.what() << "\n" << opts << "\n";
    return 2;
  }
  if (vm.count("help") || !vm.count("batch")) {
    std::cout << opts << "\n";
    return vm.count("help") ? 0 : 2;
  }
  std::string line;
  long line_number = 0;
  while (std::getline(std::cin, line)) {
    ++line_number;
    const auto first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    std::istringstream in(line);
    ParsedBody bi, bj;
    std::string error;
    if (!parse_body(in, bi, error) || !parse_body(in, bj, error)) {
      std::cerr << "shearjam contact: line " << line_number << ": " << error << "\n";
      return 2;
    }
    std::string rest;
    if (in >> rest) {
      std::cerr << "shearjam contact: line " << line_number << ": unexpected text '" << rest
                << "' after 12 fields\n";
      return 2;
    }
    try {
      const ContactGeometry g = std::visit(
          [&](const auto& si, const auto& sj) { return contact(si, bi.pose, sj, bj.pose); },
          bi.shape, bj.shape);
      std::cout << contact_json(g).dump() << "\n";
    } catch (const ContactGeometryError& e) {
      std::cerr << "shearjam contact: line " << line_number << ": " << e.what() << "\n";
      return 3;
    }
  }
  return 0;
}

}  // namespace shearjam::app
