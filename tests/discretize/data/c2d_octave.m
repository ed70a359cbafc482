% Generates c2d_octave.json, the GNU Octave control package (SLICOT-backed) reference for
% tests/discretize/test_c2d_octave.cpp. Run from this folder:
%   octave --no-gui -q c2d_octave.m
% Octave is not needed to build or run the tests; rerun this only when the plants change.
pkg load control;
plants = struct("name", {}, "A", {}, "B", {}, "C", {}, "D", {});
plants(end+1) = struct("name", "qball_x", "A", [0 1 0 0 0; 0 0 9.81 0 0; 0 0 0 1 0; 0 0 0 0 1600; 0 0 0 0 -15], ...
                       "B", [0; 0; 0; 0; 15], "C", [1 0 0 0 0], "D", 0);
plants(end+1) = struct("name", "singular", "A", [-1 1 0; 0 0 1; 0 0 -4], "B", [0; 0; 1], "C", [1 0.5 0], "D", 0);
plants(end+1) = struct("name", "triple_integrator", "A", [0 1 0; 0 0 1; 0 0 0], "B", [0; 0; 1], "C", [1 0 0], "D", 0);
plants(end+1) = struct("name", "stiff", "A", [-1 1; 0 -1e4], "B", [0; 1e4], "C", [1 1e-3], "D", 0);
plants(end+1) = struct("name", "resonant_biproper", "A", [0 1; -100 -2], "B", [0; 1], "C", [50 1], "D", 0.5);
periods = [0.001 0.005 0.02 0.05];
prewarp_rad_s = 10;
methods = {"zoh", "foh", "tustin", "prewarp", "matched", "impulse"};
cases = {};
for i = 1:numel(plants)
  P = plants(i);
  sys = ss(P.A, P.B, P.C, P.D);
  for T = periods
    w = logspace(log10(0.01 * pi / T), log10(0.95 * pi / T), 12);
    for k = 1:numel(methods)
      m = methods{k};
      if strcmp(m, "impulse") && P.D != 0
        continue;  % no impulse invariant of a Dirac
      end
      if strcmp(m, "prewarp")
        d = c2d(sys, T, "prewarp", prewarp_rad_s);
      else
        d = c2d(sys, T, m);
      end
      H = squeeze(freqresp(d, w));
      p = pole(d);
      try
        g = dcgain(d);  % infinite with a pole at z = 1
      catch
        g = Inf;
      end
      if !isfinite(g)
        g = NaN;  % written as null
      end
      c = struct("plant", P.name, "Ts", T, "method", m, "w", w, ...
                 "H_re", real(H(:)).', "H_im", imag(H(:)).', ...
                 "poles_re", real(p(:)).', "poles_im", imag(p(:)).', "dc_gain", g);
      cases{end+1} = c;
    end
  end
end
out = struct("about", ["GNU Octave " version() ", control " pkg("describe", "control"){1}.version ...
             ": c2d poles, frequency response at exp(j w Ts) and DC gain. impulse is Octave's " ...
             "unscaled convention (h_d[k] = h(k Ts)); prewarp at " num2str(prewarp_rad_s) " rad/s."], ...
             "prewarp_rad_s", prewarp_rad_s, "plants", plants, "cases", {cases});
f = fopen("c2d_octave.json", "w");
fputs(f, jsonencode(out, "ConvertInfAndNaN", true));
fclose(f);
