# The Monte-Carlo capability study of notebook 16: what scatters from one tightening to the next,
# the torque tolerance the tool must hold, and the preload the M8 joint needs.
# Every value here is an assumption of this workbook unless its note names a source; the note
# gives each one's plausible range.
source: >-
  Assumptions of this workbook, each stated with a plausible range in its note. Friction range:
  VDI 2230 Part 1 (2015), friction class B, mu = 0.08 to 0.16 (quoted from memory of the
  guideline's friction-class table, not read from a copy). Capability limits Cm >= 1.67 and
  Cmk >= 1.33: the common rule of thumb of machine-capability tests of tightening tools
  (e.g. VDI/VDE 2645 Part 2), not a value read from that guideline.
friction:
  thread_mean: {value: 0.12, unit: "", symbol: mu_G, note: "assumption: the middle of friction class B (0.08-0.16); plausible 0.10-0.14 for oiled zinc-plated steel"}
  thread_std:  {value: 0.0133, unit: "", symbol: s_mu_G, note: "assumption: the class width is +/- 3 sigma, (0.16 - 0.08)/6; plausible 0.008-0.03"}
  thread_min:  {value: 0.08, unit: "", symbol: mu_G_min, note: "VDI 2230 friction class B, lower limit; the normal draw is truncated here"}
  thread_max:  {value: 0.16, unit: "", symbol: mu_G_max, note: "VDI 2230 friction class B, upper limit; the normal draw is truncated here"}
  head_mean:   {value: 0.12, unit: "", symbol: mu_K, note: "assumption: as the thread, the middle of class B; plausible 0.10-0.14"}
  head_std:    {value: 0.0133, unit: "", symbol: s_mu_K, note: "assumption: (0.16 - 0.08)/6, drawn independently of the thread friction; plausible 0.008-0.03"}
  head_min:    {value: 0.08, unit: "", symbol: mu_K_min, note: "VDI 2230 friction class B, lower limit"}
  head_max:    {value: 0.16, unit: "", symbol: mu_K_max, note: "VDI 2230 friction class B, upper limit"}
tool:
  delay_min:      {value: 0.3, unit: "ms", symbol: tau_min, note: "assumption: the shortest processing delay from the deciding sample to the bridge switching off (the program's nominal delay is 0.5 ms; the sampling instant itself is simulated, not drawn); plausible 0.1-1 ms"}
  delay_max:      {value: 0.7, unit: "ms", symbol: tau_max, note: "assumption: the longest one; the delay is drawn uniformly between min and max (a jitter of +/- 0.2 ms about 0.5 ms); plausible 0.3-3 ms"}
  transducer_std: {value: 1.0, unit: "%", symbol: s_g, note: "assumption: the relative error of the torque measurement, normal, one sigma; a transducer tool's accuracy of 3 % quoted as 3 sigma; plausible 0.5-2 % (current-based tools 2-3 %)"}
requirement:
  torque_tolerance: {value: 10, unit: "%", symbol: tol, note: "assumption: USL and LSL at the target torque +/- 10 %, a common specification for a tightening of this class; plausible 5-15 %"}
  min_preload:      {value: 11, unit: "kN", symbol: F_M_min, note: "assumption: the clamp load the M8 joint's design needs (working load, embedding); about F_Mzul/1.7 for class B friction; plausible 8-14 kN"}
  cm_min:           {value: 1.67, unit: "", symbol: Cm_min, note: "rule of thumb of machine-capability tests (see source); some plants ask 2.0"}
  cmk_min:          {value: 1.33, unit: "", symbol: Cmk_min, note: "rule of thumb of machine-capability tests (see source); some plants ask 1.67"}
study:
  tightenings_per_joint: {value: 25, unit: "", symbol: N, note: "assumption: tightenings per test joint; ISO 5393 is often quoted with 25 per joint (not read in the standard); plausible 25-50"}
  notebook_joints:       {value: 40, unit: "", symbol: N_nb, note: "computing budget: random M8 joints per strategy in notebook 16, so that the notebook runs in a few seconds; the command line takes any N"}
m8:
  snug_torque:        {value: 5, unit: "N m", symbol: T_snug, note: "assumption: the snug torque of the torque+angle strategy, about 25 % of the final torque; plausible 3-8 N m"}
  yield_ratio:        {value: 50, unit: "%", symbol: r_yield, note: "assumption: yield is detected when the torque-angle gradient falls below this share of its value at the start of the step; plausible 30-70 %"}
