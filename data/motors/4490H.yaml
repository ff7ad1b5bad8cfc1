# Faulhaber brushless DC-servomotor 4490 H, three windings.
# Values and units are written as printed on the datasheet (decimal commas
# turned into points).  The loader converts them to SI once, at load time.
source: >-
  Report appendix, "Motor data sheet": Faulhaber Brushless DC-Servomotors
  4490 H ... B, 2 pole technology, values at 22 degC and nominal voltage.
series: 4490 H
variants: ["024B", "036B", "048B"]
default_variant: "024B"
rows:
  nominal_voltage:          {row: 1,  symbol: U_N,        unit: "V",          values: {"024B": 24,      "036B": 36,      "048B": 48}}
  terminal_resistance:      {row: 2,  symbol: R,          unit: "Ω",          values: {"024B": 0.22,    "036B": 0.44,    "048B": 0.7}}
  efficiency_max:           {row: 3,  symbol: eta_max,    unit: "%",          values: {"024B": 87,      "036B": 87,      "048B": 87}}
  no_load_speed:            {row: 4,  symbol: n_0,        unit: "min⁻¹",      values: {"024B": 9700,    "036B": 10400,   "048B": 10800}}
  no_load_current:          {row: 5,  symbol: I_0,        unit: "A",          values: {"024B": 0.527,   "036B": 0.397,   "048B": 0.317}}
  stall_torque:             {row: 6,  symbol: M_H,        unit: "mNm",        values: {"024B": 2635,    "036B": 2760,    "048B": 2978}}
  friction_torque_static:   {row: 7,  symbol: C_0,        unit: "mNm",        values: {"024B": 4.96,    "036B": 4.96,    "048B": 4.96}}
  friction_torque_dynamic:  {row: 8,  symbol: C_v,        unit: "mNm/min⁻¹",  values: {"024B": 7.72e-4, "036B": 7.72e-4, "048B": 7.72e-4}}
  speed_constant:           {row: 9,  symbol: k_n,        unit: "min⁻¹/V",    values: {"024B": 395,     "036B": 283,     "048B": 220}}
  back_emf_constant:        {row: 10, symbol: k_E,        unit: "mV/min⁻¹",   values: {"024B": 2.53,    "036B": 3.54,    "048B": 4.56}}
  torque_constant:          {row: 11, symbol: k_M,        unit: "mNm/A",      values: {"024B": 24.2,    "036B": 33.8,    "048B": 43.5}}
  current_constant:         {row: 12, symbol: k_I,        unit: "A/mNm",      values: {"024B": 0.041,   "036B": 0.03,    "048B": 0.023}}
  slope_n_M_curve:          {row: 13, symbol: dn/dM,      unit: "min⁻¹/mNm",  values: {"024B": 3.6,     "036B": 3.7,     "048B": 3.5}}
  terminal_inductance:      {row: 14, symbol: L,          unit: "μH",         values: {"024B": 73,      "036B": 142,     "048B": 235}}
  mechanical_time_constant: {row: 15, symbol: tau_m,      unit: "ms",         values: {"024B": 4.9,     "036B": 5,       "048B": 4.8}}
  rotor_inertia:            {row: 16, symbol: J,          unit: "gcm²",       values: {"024B": 130,     "036B": 130,     "048B": 130}}
  angular_acceleration_max: {row: 17, symbol: alpha_max,  unit: "·10³rad/s²", values: {"024B": 203,     "036B": 212,     "048B": 229}}
  rated_torque:             {row: 31, symbol: M_N,        unit: "mNm",        values: {"024B": 148,     "036B": 139,     "048B": 137}}
  rated_current:            {row: 32, symbol: I_N,        unit: "A",          values: {"024B": 7.45,    "036B": 5.06,    "048B": 3.91}}
  rated_speed:              {row: 33, symbol: n_N,        unit: "min⁻¹",      values: {"024B": 9650,    "036B": 10470,   "048B": 10930}}
  # Thermal rows (printed once for all three windings; "R_th1 / R_th2" and "tau_w1 / tau_w2" are one
  # row each on the sheet, split here into two keys).  Rated values assume R_th2 reduced by 25 %
  # (the sheet's note); the file holds R_th2 as printed, the model applies the reduction.
  thermal_resistance_winding_housing: {row: 18, symbol: R_th1,  unit: "K/W", values: {"024B": 0.96, "036B": 0.96, "048B": 0.96}}
  thermal_resistance_housing_ambient: {row: 18, symbol: R_th2,  unit: "K/W", values: {"024B": 3.9,  "036B": 3.9,  "048B": 3.9}}
  thermal_time_constant_winding:      {row: 19, symbol: tau_w1, unit: "s",   values: {"024B": 23,   "036B": 23,   "048B": 23}}
  thermal_time_constant_motor:        {row: 19, symbol: tau_w2, unit: "s",   values: {"024B": 1222, "036B": 1222, "048B": 1222}}
  winding_temperature_max:            {row: 20, symbol: T_w_max, unit: "°C", values: {"024B": 125,  "036B": 125,  "048B": 125}}
  ambient_temperature:                {symbol: T_amb,           unit: "°C",  values: {"024B": 22,   "036B": 22,   "048B": 22}}
  thermal_resistance_reduction_rated: {symbol: R_th2 reduction, unit: "%", values: {"024B": 25, "036B": 25, "048B": 25}, note: "the sheet's note on its rated values: 'The R_th2 value has been reduced by 25%'"}
