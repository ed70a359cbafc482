#include "sdtk/identify/figures.h"

#include <fmt/format.h>
#include <fstream>

#include "sdtk/model/error.h"
#include "sdtk/model/gnuplot.h"

namespace sdtk::identify {
std::vector<std::string> write_fit_figures(const std::string& dir, const std::vector<std::string>& stems,
                                           const std::vector<MotorLog>& logs, const FitResult& result) {
  std::vector<std::string> pngs;
  for (std::size_t i = 0; i < logs.size(); ++i) {
    const MotorLog& log = logs[i];
    const LogFit& lf = result.logs.at(i);
    const Eigen::VectorXd yhat = simulate_output(log, result.delta.value, result.Kf.value, lf.values);
    const std::string base = dir + "/" + stems.at(i);
    {
      std::ofstream dat(base + ".dat");
      if (!dat) throw InputError(fmt::format("{}.dat: cannot write file", base));
      dat << "# t [s], measured, simulated, residual [" << log.spec.output_unit << "]\n";
      for (Eigen::Index k = 0; k < log.size(); ++k)
        dat << fmt::format("{:.9g} {:.9g} {:.9g} {:.9g}\n", log.t[k], log.y[k], yhat[k], log.y[k] - yhat[k]);
    }
    const std::string title =
        fmt::format("{}: delta = {:.4g} rad/s, fit {:.1f} %", stems[i], result.delta.value, lf.residuals.fit_percent);
    {
      std::ofstream gp(base + ".gp");
      if (!gp) throw InputError(fmt::format("{}.gp: cannot write file", base));
      gp << "set terminal pngcairo noenhanced size 900,600 font ',10'\n"
         << "set output " << gnuplot_quoted(stems[i] + ".png") << "\n"
         << "set multiplot layout 2,1 title " << gnuplot_quoted(title) << "\n"
         << "set grid\nset ylabel " << gnuplot_quoted("output [" + log.spec.output_unit + "]") << "\n"
         << "plot " << gnuplot_quoted(stems[i] + ".dat")
         << " using 1:2 with points pt 7 ps 0.4 lc rgb '#777777' title 'measured', \\\n"
         << "     '' using 1:3 with lines lw 2 lc rgb '#cc3311' title 'simulated (fitted model)'\n"
         << "set xlabel 'time [s]'\nset ylabel " << gnuplot_quoted("residual [" + log.spec.output_unit + "]") << "\n"
         << "plot " << gnuplot_quoted(stems[i] + ".dat") << " using 1:4 with lines lc rgb '#0077bb' notitle\n"
         << "unset multiplot\n";
    }
    run_gnuplot(dir, stems[i] + ".gp", stems[i] + ".gnuplot.log");
    pngs.push_back(base + ".png");
  }
  return pngs;
}

}  // namespace sdtk::identify
