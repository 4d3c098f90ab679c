#include "bench/eval/plot.h"

#include <sys/wait.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <sstream>

#include "bench/eval/record.h"
#include "bench/eval/tables.h"
#include "common/error.h"

namespace mtp::eval {
namespace fs = std::filesystem;

namespace {

std::string Quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

int RunShell(const std::string& cmd) {
  const int rc = std::system(cmd.c_str());
  return rc == -1 ? -1 : WEXITSTATUS(rc);
}

// gnuplot string literal (double quotes; underscores would be subscripts in enhanced mode).
std::string GpText(const std::string& s) {
  std::string q = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') q += '\\';
    q += c;
  }
  return q + "\"";
}

void RunGnuplot(const fs::path& script) {
  const std::string cmd =
      "gnuplot " + Quote(script.string()) + " 2>" + Quote(script.string() + ".err");
  if (RunShell(cmd) != 0)
    throw SystemError(
        Msg("gnuplot failed on '", script.string(), "' (see ", script.string(), ".err)"));
  std::error_code ec;
  fs::remove(script.string() + ".err", ec);
}

const char* kTerminal = "set terminal pngcairo size 900,500 font 'sans,10' noenhanced\n";

}  // namespace

bool GnuplotAvailable(std::string* why) {
  if (RunShell("gnuplot --version >/dev/null 2>&1") == 0) return true;
  if (why)
    *why =
        "gnuplot is not installed (Debian package gnuplot-nox; scripts/install-deps.sh installs "
        "it)";
  return false;
}

int WritePlots(const std::string& dir) {
  std::string why;
  if (!GnuplotAvailable(&why)) throw SystemError(why);
  const auto tables = LoadTables(dir);
  const fs::path pdir = fs::path(dir) / "plots";
  fs::create_directories(pdir);
  int n = 0;
  for (const auto& t : tables) {
    // Bar chart: one cluster per task (+ mean), one bar per method.
    std::ostringstream dat;
    std::vector<std::string> cols = t.tasks;
    cols.push_back("mean");
    dat << "# task";
    for (const auto& r : t.rows)
      dat << "\t" << GpText(r.label) << "\t"
          << "std";
    dat << "\n";
    for (const auto& c : cols) {
      dat << c;
      for (const auto& r : t.rows) {
        CellStats s;
        if (c == "mean") {
          s = r.Mean(t.tasks);
        } else if (auto it = r.cells.find(c); it != r.cells.end()) {
          s = Summarize(it->second);
        }
        if (s.present)
          dat << "\t" << s.mean << "\t" << s.std;
        else
          dat << "\tNaN\tNaN";
      }
      dat << "\n";
    }
    const std::string stem = t.FileStem();
    WriteTextAtomic((pdir / (stem + ".dat")).string(), dat.str());
    std::ostringstream gp;
    gp << kTerminal << "set output " << GpText((pdir / (stem + ".png")).string()) << "\n"
       << "set title "
       << GpText((t.id.empty() ? "suite " + t.suite : "Table " + t.id) + ": " + t.condition +
                 " success rate (mean +/- std over seeds)")
       << "\nset style data histograms\nset style histogram errorbars gap 2 lw 1\n"
       << "set style fill solid 0.8 border -1\nset yrange [0:1.05]\nset ylabel 'success rate'\n"
       << "set key outside right top\nset grid ytics\nset datafile separator '\\t'\n"
       << "set datafile missing 'NaN'\n";
    gp << "plot ";
    for (size_t i = 0; i < t.rows.size(); ++i) {
      gp << (i ? ", " : "") << GpText((pdir / (stem + ".dat")).string()) << " using " << 2 + 2 * i
         << ":" << 3 + 2 * i << (i == 0 ? ":xtic(1)" : "") << " title " << GpText(t.rows[i].label);
    }
    gp << "\n";
    const fs::path script = pdir / (stem + ".gp");
    WriteTextAtomic(script.string(), gp.str());
    RunGnuplot(script);
    ++n;

    // Fig. 5: methods with a figure_x against x, the best other method as a line.
    std::vector<const TableRow*> on_fig, others;
    for (const auto& r : t.rows) (r.figure_x > 0 ? on_fig : others).push_back(&r);
    if (on_fig.empty()) continue;
    std::sort(on_fig.begin(), on_fig.end(),
              [](const TableRow* a, const TableRow* b) { return a->figure_x < b->figure_x; });
    std::ostringstream fdat;
    fdat << "x\tmean\tstd\n";
    for (const TableRow* r : on_fig) {
      const CellStats s = r->Mean(t.tasks);
      if (s.present) fdat << r->figure_x << "\t" << s.mean << "\t" << s.std << "\n";
    }
    double best = -1.0;
    std::string best_label;
    for (const TableRow* r : others) {
      const CellStats s = r->Mean(t.tasks);
      if (s.present && s.mean > best) {
        best = s.mean;
        best_label = r->label;
      }
    }
    const std::string fstem = "fig5_" + t.FileStem();
    WriteTextAtomic((pdir / (fstem + ".dat")).string(), fdat.str());
    std::ostringstream fg;
    fg << kTerminal << "set output " << GpText((pdir / (fstem + ".png")).string()) << "\n"
       << "set title "
       << GpText("mean success rate over tasks against flow steps T (" + t.condition + ")")
       << "\nset xlabel 'flow steps T'\nset ylabel 'mean success rate'\nset yrange [0:1.05]\n"
       << "set grid\nset key bottom right\nset offsets 0.5, 0.5, 0, 0\n"
       << "set datafile separator '\\t'\n";
    fg << "plot " << GpText((pdir / (fstem + ".dat")).string())
       << " using 1:2:3 with yerrorlines lw 2 pt 7 title 'MTP (mean +/- std)'";
    if (best >= 0)
      fg << ", " << best << " with lines dt 2 lw 2 title "
         << GpText("best baseline: " + best_label);
    fg << "\n";
    const fs::path fscript = pdir / (fstem + ".gp");
    WriteTextAtomic(fscript.string(), fg.str());
    RunGnuplot(fscript);
    ++n;
  }
  return n;
}

}  // namespace mtp::eval
