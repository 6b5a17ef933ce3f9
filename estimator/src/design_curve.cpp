#include "ndcomp/estimator/design_curve.hpp"

#include <fmt/format.h>

#include <cmath>
#include <optional>

#include "ndcomp/core/csv.hpp"

namespace ndcomp::est {

Expected<DesignCurve> read_design_curve(const std::string& file, std::string_view text) {
  CsvResult csv = parse_csv(file, text);
  if (!csv.table) return Error{format_all(csv.diagnostics)};
  const CsvTable& t = *csv.table;
  std::string missing;
  auto need = [&](const char* name) {
    auto c = t.column(name);
    if (!c) missing += fmt::format("{}{}", missing.empty() ? "" : ", ", name);
    return c;
  };
  const auto x = need("x"), y = need("y"), z = need("z");
  if (!missing.empty()) {
    return Error::at(file, {1, 1},
                     fmt::format("missing column{} {} (a design curve needs the tool tip x, y, z [mm]; "
                                 "i, j, k and run are optional)",
                                 missing.find(',') == std::string::npos ? "" : "s", missing));
  }
  const auto i = t.column("i"), j = t.column("j"), k = t.column("k"), run = t.column("run");
  if ((i || j || k) && !(i && j && k)) {
    return Error::at(file, {1, 1}, "the tool axis needs all three columns i, j, k");
  }
  if (t.rows() < 2) {
    return Error::at(file, {},
                     fmt::format("{} row{} of points, at least 2 needed", t.rows(), t.rows() == 1 ? "" : "s"));
  }
  DesignCurve out;
  for (std::size_t r = 0; r < t.rows(); ++r) {
    for (const auto& c : {x, y, z, i, j, k, run}) {
      if (c && std::isnan(t.at(r, *c))) {
        return Error::at(file, {t.lines[r], 0}, fmt::format("column {}: empty cell", t.columns[*c]));
      }
    }
    out.tips.emplace_back(t.at(r, *x), t.at(r, *y), t.at(r, *z));
    if (i) {
      const Vec3 a(t.at(r, *i), t.at(r, *j), t.at(r, *k));
      if (!(a.norm() > 1e-9)) {
        return Error::at(file, {t.lines[r], 0},
                         fmt::format("tool axis ({}, {}, {}) has no direction", a.x(), a.y(), a.z()));
      }
      out.axes.push_back(a.normalized());
    }
    if (run && r > 0 && t.at(r, *run) != t.at(r - 1, *run)) out.breaks.push_back(r);
  }
  return out;
}

std::string design_curve_csv(const std::vector<Vec3>& tips, const std::vector<Vec3>& axes) {
  std::string out = "x,y,z,i,j,k\n";
  for (std::size_t r = 0; r < tips.size(); ++r) {
    const Vec3& p = tips[r];
    const Vec3& a = axes[r];
    out += fmt::format("{:.7f},{:.7f},{:.7f},{:.9f},{:.9f},{:.9f}\n", p.x(), p.y(), p.z(), a.x(), a.y(), a.z());
  }
  return out;
}

}  // namespace ndcomp::est
