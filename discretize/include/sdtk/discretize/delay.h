#pragma once
// Input delays of sampled plants. A real loop applies u[k] one computation after the
// sample (delay = Ts), or part of a sample later; both are exact under ZOH by augmenting
// the state with the held inputs still in the pipeline (modified z-transform).
#include "sdtk/model/state_space.h"

namespace sdtk {

/// ZOH equivalent with period Ts (s) of the continuous sys whose input arrives delay_s
/// seconds late: u(t) = u[j] for t in [j Ts + delay_s, (j+1) Ts + delay_s).
/// With delay_s = k Ts + tau, 0 <= tau < Ts, the state is [x[i]; u[i-k-1]; ...; u[i-1]]
/// (the u[i-k-1] block only when tau > 0) and
///   x[i+1] = e^{A Ts} x[i] + G1 u[i-k-1] + G0 u[i-k],
///   G0 = int_0^{Ts-tau} e^{A s} ds B,  G1 = e^{A (Ts-tau)} int_0^tau e^{A s} ds B,
/// the output y[i] = C x[i] + D u(i Ts) with the input then applied. A delay within 1e-9 Ts
/// of a whole number of samples is taken as that number. delay_s = 0 is plain ZOH.
/// Throws InputError for a discrete sys, Ts <= 0 or a negative or non-finite delay.
StateSpace zoh_with_input_delay(const StateSpace& sys, double Ts, double delay_s);

/// A discrete system whose input is delayed by `samples` whole samples: the state grows by
/// samples * inputs() held values. Throws InputError for a continuous sys or samples < 0.
StateSpace delay_input_samples(const StateSpace& sys, int samples);

}  // namespace sdtk
