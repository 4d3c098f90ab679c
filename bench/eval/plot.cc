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

namespace {

std::string Rate(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3f", v);
  return buf;
}

// Fig. 5 of a table whose methods have a figure_x: their mean success over tasks against x
// (mean +/- std over seeds), the paper's mean at the same x where the paper has one, and every
// other method as a horizontal line beside the paper's (dashed, dotted). Returns 1 if drawn.
int WriteFigure5(const ResultsTable& t, const PaperTable& paper, const fs::path& pdir) {
  std::vector<const TableRow*> on_fig, others;
  for (const auto& r : t.rows) (r.figure_x > 0 ? on_fig : others).push_back(&r);
  if (on_fig.empty()) return 0;
  std::sort(on_fig.begin(), on_fig.end(),
            [](const TableRow* a, const TableRow* b) { return a->figure_x < b->figure_x; });
  auto paper_mean = [&](const TableRow& r) {
    const auto* row = r.paper.empty() ? nullptr : FindPaperRow(paper, t.id, t.condition, r.paper);
    auto v = row ? row->find("mean") : std::map<std::string, double>::const_iterator();
    return row && v != row->end() ? v->second : -1.0;
  };
  std::ostringstream fdat, pdat;
  fdat << "x\tmean\tstd\n";
  pdat << "x\tpaper_mean\n";
  for (const TableRow* r : on_fig) {
    const CellStats s = r->Mean(t.tasks);
    if (s.present) fdat << r->figure_x << "\t" << s.mean << "\t" << s.std << "\n";
    if (paper_mean(*r) >= 0) pdat << r->figure_x << "\t" << paper_mean(*r) << "\n";
  }
  const std::string fstem = "fig5_" + t.FileStem();
  const fs::path data = pdir / (fstem + ".dat"), paper_data = pdir / (fstem + "_paper.dat");
  WriteTextAtomic(data.string(), fdat.str());
  WriteTextAtomic(paper_data.string(), pdat.str());
  std::ostringstream fg;
  fg << kTerminal << "set output " << GpText((pdir / (fstem + ".png")).string()) << "\n"
     << "set title "
     << GpText("mean success rate over tasks against flow steps T (" + t.condition + ")")
     << "\nset xlabel 'flow steps T'\nset ylabel 'mean success rate'\nset yrange [0:1.05]\n"
     << "set grid\nset key outside right top\nset offsets 0.5, 0.5, 0, 0\n"
     << "set datafile separator '\\t'\n";
  fg << "plot " << GpText(data.string())
     << " using 1:2:3 with yerrorlines lw 2 pt 7 lc 1 title 'MTP (mean +/- std)', "
     << GpText(paper_data.string()) << " using 1:2 with points pt 6 ps 2 lc 1 title 'paper: MTP'";
  int colour = 2;
  for (const TableRow* r : others) {
    const CellStats s = r->Mean(t.tasks);
    if (s.present)
      fg << ", " << s.mean << " with lines dt 2 lw 2 lc " << colour << " title "
         << GpText(r->label + " " + Rate(s.mean));
    if (paper_mean(*r) >= 0)
      fg << ", " << paper_mean(*r) << " with lines dt 3 lw 1 lc " << colour << " title "
         << GpText("paper: " + r->paper + " " + Rate(paper_mean(*r)));
    ++colour;
  }
  fg << "\n";
  const fs::path fscript = pdir / (fstem + ".gp");
  WriteTextAtomic(fscript.string(), fg.str());
  RunGnuplot(fscript);
  return 1;
}

}  // namespace

int WritePlots(const std::string& dir, const std::string& paper_csv) {
  std::string why;
  if (!GnuplotAvailable(&why)) throw SystemError(why);
  const auto tables = LoadTables(dir);
  if (!paper_csv.empty() && !fs::is_regular_file(paper_csv))
    throw InputError(Msg("--paper '", paper_csv, "' is not a file"));
  const PaperTable paper = ReadPaperTable(paper_csv.empty() ? DefaultPaperTablePath() : paper_csv);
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
       // The key goes below the bars: beside them it takes the width the task labels need.
       << "set key outside below center horizontal\nset grid ytics\n"
       << "set datafile separator '\\t'\n"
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

    n += WriteFigure5(t, paper, pdir);
  }
  return n;
}

}  // namespace mtp::eval
