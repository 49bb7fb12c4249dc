// The bank-bound result as text tables and as JSON (bank_bound.h).
#include <cstdio>
#include <string>

#include "bank_bound.h"
#include "format_util.h"
#include "json_writer.h"

namespace volmem::analysis {

namespace {
std::string vec_text(Vec3 v) {
  char buf[80];
  std::snprintf(buf, sizeof buf, "(%.3f,%.3f,%.3f)", v.x, v.y, v.z);
  return buf;
}

// "slice phases 0, 0.25, 0.5, 0.75 and the PAPER framing's" (voxels beyond the nearest corner)
std::string phases_text(const BankBoundOptions& o) {
  std::string s = "slice phases";
  for (size_t i = 0; i < o.slice_phases.size(); ++i)
    s += std::string(i ? (i + 1 == o.slice_phases.size() && !o.paper_phase ? " and " : ", ") : " ") +
         format_number(o.slice_phases[i], 4);
  if (o.paper_phase) s += std::string(o.slice_phases.empty() ? " " : " and ") + "the PAPER framing's";
  return s + " (voxels beyond the nearest corner; view name +phase)";
}

// The one-bank report: the same table with the bound in N^2*n units (the paper's 4n analytic, 3n
// simulated, are 4 and 3 of them).
std::string format_one_bank_text(const BankBoundResult& r) {
  const BankBoundOptions& o = r.options;
  const uint64_t n3 = uint64_t(o.subcube_edge) * o.subcube_edge * o.subcube_edge;
  const double unit = double(bound_unit_voxels(o));
  const std::string uname = bound_unit_name(o);
  TextTable t;
  t.header = {"view", "direction", "work units", "largest unit (sub-cubes)", "bank (sub-cubes)",
              "bank voxels (8 units)", "per unit", "bank / " + uname, "vs analytic", "fills at bound"};
  for (const ViewBound& v : r.views)
    t.rows.push_back({v.view.name, vec_text(v.view.dir), format_number(v.work_units), format_number(v.largest_unit),
                      format_number(v.min_slots), format_number(v.min_slots * n3), format_number(v.min_slots * n3 / 8),
                      format_number(double(v.min_slots * n3) / unit, 3),
                      format_number(double(v.min_slots * n3) / r.analytic_voxels, 3), format_number(v.fills_at_bound)});
  std::string s = "bank bound, criterion one-bank (every work unit's whole Need set fits in one bank, the paper's "
                  "Appendix I): N=" + std::to_string(o.volume_edge) + " n=" + std::to_string(o.subcube_edge) +
                  " (sub-cube edge in object voxels, DESIGN §2.2), banks=" + std::to_string(o.banks) + ", " +
                  (o.segment_rows ? "segments of " + std::to_string(o.segment_rows) + " rows" : std::string("whole slices")) +
                  "; fills at bound from the two-bank assignment with " +
                  (o.lookahead < 0 ? std::string("banks closing when full") : "the renderer closing banks, prefetch " + std::to_string(o.lookahead) + " units ahead") +
                  "; " + phases_text(o) + "\n\n" + t.to_text();
  if (r.views.empty()) return s;
  const ViewBound& w = r.views[r.worst];
  s += "\nbound: " + format_number(r.bound_voxels) + " voxels per bank over 8 units (" + format_number(r.bound_voxels / 8) +
       " per unit, " + format_number(r.bound_voxels / n3) + " sub-cubes) = " + format_number(r.bound_voxels / unit, 4) + " " +
       uname + "\n";
  s += "worst view: " + w.view.name + " " + vec_text(w.view.dir) + "\n";
  s += std::string("analytic bound: ") + (o.segment_rows ? "3n*N*S_z = " : "N^2*4n = ") + format_number(r.analytic_voxels) +
       " voxels (" + format_number(r.analytic_voxels / unit, 4) + " " + uname + "); simulated/analytic = " +
       format_number(r.ratio, 4) + "\n";
  return s;
}
}  // namespace

std::string format_bank_bound_text(const BankBoundResult& r) {
  if (r.options.criterion == BankCriterion::kOneBank) return format_one_bank_text(r);
  const BankBoundOptions& o = r.options;
  const uint64_t n3 = uint64_t(o.subcube_edge) * o.subcube_edge * o.subcube_edge;
  TextTable t;
  t.header = {"view", "direction", "work units", "largest unit (sub-cubes)", "bank (sub-cubes)",
              "bank voxels (8 units)", "per unit", "vs analytic", "fills at bound"};
  for (const ViewBound& v : r.views) {
    t.rows.push_back({v.view.name + (v.monotone_near_bound ? "" : " (!)"), vec_text(v.view.dir),
                      format_number(v.work_units), format_number(v.largest_unit), format_number(v.min_slots),
                      format_number(v.min_slots * n3), format_number(v.min_slots * n3 / 8),
                      format_number(double(v.min_slots * n3) / r.analytic_voxels, 3), format_number(v.fills_at_bound)});
  }
  std::string s = "bank bound: N=" + std::to_string(o.volume_edge) + " n=" + std::to_string(o.subcube_edge) +
                  " (sub-cube edge in object voxels, DESIGN §2.2), banks=" + std::to_string(o.banks) +
                  " (a work unit must fit in " + std::to_string(o.banks - 1) + "), " +
                  (o.segment_rows ? "segments of " + std::to_string(o.segment_rows) + " rows" : std::string("whole slices")) +
                  ", " + (o.lookahead < 0 ? std::string("banks close when full") : "renderer closes banks, prefetch " + std::to_string(o.lookahead) + " units ahead") +
                  "; " + phases_text(o) + "\n\n" + t.to_text();
  bool monotone = true;
  for (const ViewBound& v : r.views) monotone &= v.monotone_near_bound;
  if (!monotone) s += "(!) a bank size below this view's bound also fits: the fit is not monotonic in the bank size here\n";
  if (r.views.empty()) return s;
  if (r.raised_for_all_views) s += "(the largest per-view bound did not fit every view; it was raised until it did)\n";
  const ViewBound& w = r.views[r.worst];
  s += "\nbound: " + format_number(r.bound_voxels) + " voxels per bank over 8 units (" +
       format_number(r.bound_voxels / 8) + " per unit, " + format_number(r.bound_voxels / n3) + " sub-cubes)\n";
  s += "worst view: " + w.view.name + " " + vec_text(w.view.dir) + "\n";
  s += std::string("analytic bound: ") + (o.segment_rows ? "3n*N*S_z = " : "N^2*4n = ") + format_number(r.analytic_voxels) +
       " voxels; simulated/analytic = " + format_number(r.ratio, 4) + "\n";
  return s;
}

std::string format_bank_bound_json(const BankBoundResult& r) {
  const BankBoundOptions& o = r.options;
  const uint64_t n3 = uint64_t(o.subcube_edge) * o.subcube_edge * o.subcube_edge;
  const double unit = double(bound_unit_voxels(o));
  JsonWriter j;
  // a top-level member on a line of its own
  auto member = [&j](const char* name) -> JsonWriter& { return j.line(2).key(name); };
  auto num = [&](const char* name, double v) { member(name).number(v, 9); };
  j.begin_object();
  member("criterion").string(criterion_name(o.criterion));
  num("volume_edge", o.volume_edge);
  num("subcube_edge", o.subcube_edge);
  member("convention").string("sub-cube edge n in object voxels; bank sizes in voxels over all 8 units");
  num("banks", o.banks);
  num("segment_rows", o.segment_rows);
  member("slice_phases").begin_array();
  for (double p : o.slice_phases) j.number(p, 9);
  j.end_array().key("paper_phase").boolean(o.paper_phase);
  member("lookahead").integer(o.lookahead);
  member("fill_rule").string(fill_rule_name(o));
  num("bound_voxels", r.bound_voxels);
  num("bound_voxels_per_unit", r.bound_voxels / 8);
  member("bound_unit").string(bound_unit_name(o)).key("bound_unit_voxels").number(unit, 9);
  num("bound_in_units", r.bound_voxels / unit);
  num("analytic_in_units", r.analytic_voxels / unit);
  num("largest_unit_subcubes", r.largest_unit);
  num("analytic_voxels", r.analytic_voxels);
  num("ratio", r.ratio);
  member("verified_all_views").boolean(true);
  member("raised_for_all_views").boolean(r.raised_for_all_views);
  member("worst_view").string(r.views.empty() ? "" : r.views[r.worst].view.name);
  member("views").begin_array();
  for (const ViewBound& v : r.views) {
    j.line(4).begin_object().key("name").string(v.view.name);
    j.key("direction").begin_array().number(v.view.dir.x, 9).number(v.view.dir.y, 9).number(v.view.dir.z, 9).end_array();
    j.key("fov_deg").number(v.view.fov_deg, 9).key("phase").number(v.view.phase, 9);
    j.key("paper_phase").boolean(v.view.paper_phase);
    j.key("work_units").number(v.work_units, 9).key("largest_unit_subcubes").number(v.largest_unit, 9);
    j.key("bank_subcubes").number(v.min_slots, 9).key("bank_voxels").number(v.min_slots * n3, 9);
    j.key("bank_in_units").number(double(v.min_slots * n3) / unit, 9);
    j.key("fills_at_bound").number(v.fills_at_bound, 9);
    j.key("monotone_near_bound").boolean(v.monotone_near_bound).end_object();
  }
  j.line(2).end_array().line(0).end_object();
  return j.text() + "\n";
}

}  // namespace volmem::analysis
