# The M8x1.25 hex head bolt of strength class 8.8 as VDI 2230 Part 1 sees it (notebook 15).
# Values as printed in the sources named below; the notes say which values are stated assumptions.
source: >-
  Thread geometry: the ISO metric coarse thread tables (ISO 724 for d_2, ISO 898-1 for d_3 and the
  stress area A_s, the VDI 2230 thread table for A_d3), as widely reproduced; no primary copy of
  these tables was read for the workbook, so notebook 15 recomputes every one from the basic
  profile (ISO 68-1) and compares. Head and hole: ISO 4017 product grade A (d_w,min) and ISO 273
  medium series, as widely tabulated (no primary copy read). Strength class 8.8: ISO 898-1
  (R_p0.2 min and R_m nom for d <= 16 mm). Assembly utilisation nu = 0.9: VDI 2230-1, as stated
  for the tabulated torques by Bossard, "Approximate values for metric coarse threads, VDI 2230",
  https://www.bossard.com (basis: VDI 2230 edition 2015, 90 % utilisation of R_p0.2, clearance
  holes ISO 273 medium). Published 1986-edition table values: Maryland Metrics, "Technical
  information and data", table "Preload FV and tightening torque MA for screws and nuts with
  bearing surfaces according to ISO 4762, 4014, 4017 resp. 4032 ... 90 % of the yield strength is
  utilized by preload and torque stress" (https://ja.scribd.com/document/138461434/Fastners-and-Torques).
  A second published torque: Strobl StroComp 433 operating manual, tightening torque table for
  mu_total = 0.14, M8 (across flats 13), p. 99. Bolt resilience substitute lengths: VDI 2230-1,
  as widely reproduced (no primary copy read). The hardening above R_p0.2 and the free thread
  length are stated assumptions.
thread:
  nominal_diameter: {value: 8,     unit: "mm",   symbol: d}
  pitch:            {value: 1.25,  unit: "mm",   symbol: P}
  pitch_diameter:   {value: 7.188, unit: "mm",   symbol: d_2,    note: "ISO 724 table value"}
  minor_diameter:   {value: 6.466, unit: "mm",   symbol: d_3,    note: "bolt minor diameter, ISO 898-1 table value"}
  stress_area:      {value: 36.6,  unit: "mm^2", symbol: A_s,    note: "tensile stress area, ISO 898-1 table value"}
  minor_area:       {value: 32.8,  unit: "mm^2", symbol: A_d3,   note: "minor-diameter area, VDI 2230 thread table value"}
  flank_angle:      {value: 60,    unit: "degree", symbol: beta, note: "ISO 68-1 basic profile"}
head:
  bearing_diameter: {value: 11.63, unit: "mm",   symbol: d_W,    note: "outer diameter of the head's bearing face, ISO 4017 grade A d_w,min"}
  hole_diameter:    {value: 9,     unit: "mm",   symbol: d_h,    note: "clearance hole, ISO 273 medium series"}
grade:
  yield_strength:   {value: 640,   unit: "MPa",  symbol: R_p0.2, note: "ISO 898-1, class 8.8, d <= 16 mm, minimum"}
  tensile_strength: {value: 800,   unit: "MPa",  symbol: R_m,    note: "ISO 898-1, class 8.8, nominal"}
  hardening_modulus: {value: 2.5,  unit: "GPa",  symbol: E_t,
                      note: "assumption: the slope of a bilinear stress-strain law above R_p0.2, about (R_m - R_p0.2)/(uniform elongation 6 %); plausible 1-5 GPa"}
resilience:
  head_length_ratio:     {value: 0.5, unit: "", symbol: l_SK/d, note: "VDI 2230-1 substitute length of a hex head"}
  engaged_thread_ratio:  {value: 0.5, unit: "", symbol: l_G/d,  note: "VDI 2230-1 substitute length of the engaged thread"}
  nut_ratio:             {value: 0.4, unit: "", symbol: l_M/d,  note: "VDI 2230-1 substitute length of the nut (through-bolted joint)"}
  free_thread_length:    {value: 12,  unit: "mm", symbol: l_Gew,
                          note: "assumption: loaded thread between nut and shank (ISO 4014 M8 x 110, thread length 22 mm, less the nut); plausible 0 (shank to the nut) to the clamp length (fully threaded)"}
assembly:
  utilisation:      {value: 0.9,   unit: "",     symbol: nu,     note: "VDI 2230-1: the share of R_p0.2 the equivalent stress may use in assembly"}
published:
  t1986_mu_low:      {value: 0.08, unit: "",    note: "mu_ges = mu_G = mu_K of the 1986-edition table's column"}
  t1986_preload_low: {value: 18500, unit: "N",  note: "F_V, 8.8, M8, printed as 18 500 N"}
  t1986_torque_low:  {value: 17,   unit: "N*m", note: "M_A, 8.8, M8"}
  t1986_mu_high:     {value: 0.10, unit: ""}
  t1986_preload_high: {value: 17900, unit: "N", note: "printed as 17 900 N"}
  t1986_torque_high: {value: 20,   unit: "N*m"}
  t1986_preload_step: {value: 100, unit: "N",   note: "the table prints preloads in steps of 100 N"}
  t1986_torque_step: {value: 1,    unit: "N*m", note: "the table prints whole N*m"}
  strobl_mu:         {value: 0.14, unit: "",    note: "mu_total of the Strobl table"}
  strobl_torque:     {value: 25,   unit: "N*m", note: "M8, class 8.8"}
  strobl_torque_step: {value: 1,   unit: "N*m", note: "the table prints whole N*m"}
