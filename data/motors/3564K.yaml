# FAULHABER brushless DC-servomotor 3564 K ... B, four windings: a second,
# much smaller motor than the report's 4490 H (stall torque about 0.4 N m
# against 2.6 N m), for groups that are given another motor.
# Values and units are written as printed on the datasheet (decimal commas
# turned into points, thousands spaces removed, "2,4 .10-4" written 2.4e-4).
# The loader converts them to SI once, at load time.
#
# This older sheet prints no "Rated values for continuous operation" block.
# It prints "Recommended values - mathematically independent of each other"
# instead (rows 28-30: speed up to n_e max, torque up to M_e max, current up
# to I_e max), whose footnotes read "at 22 000 rpm" and "thermal resistance
# Rth 2 by 55% redu[ced]" (the 4490 H sheet reduces R_th2 by 25 %).  The
# continuous torque and current are copied into rated_torque and
# rated_current, the roles they play here; see each row's note.
# rated_speed is NOT printed: it is left out, and nothing the workbook
# computes uses it (the datasheet tables show "not printed").
#
# Printed but not a workbook row: output power P2 max. (row 3) 109 / 101 /
# 101 / 101 W; operating temperature range -30 ... +125 °C (row 21); shaft
# load, play, housing (aluminium, black anodized), weight 310 g (rows 22-27);
# speed up to n_e max. 27 000 rpm for every winding (row 28).
#
# Thermal rows: row 19, R_th1 / R_th2 = 2.5 / 6.3 K/W; row 20, tau_w1 /
# tau_w2 = 23 / 1 175 s, the same for every winding (in `rows` below).  The
# sheet prints no separate maximum winding temperature, only the operating
# temperature range -30 ... +125 °C (row 21): winding_temperature_max takes
# its upper end.
source: >-
  FAULHABER datasheet "Brushless DC-Servomotors 47,1 mNm, Series 3564 ... B"
  (3564 K 012 B, 024 B, 036 B, 048 B; older layout with rpm units and
  "Recommended values"; the edition is not printed in the copy read), as
  re-hosted at https://paperzz.com/doc/7763922/47-1-mnm-brushless-dc.
  Values at 22 degC and nominal voltage.
series: 3564 K
variants: ["012B", "024B", "036B", "048B"]
default_variant: "036B"
rows:
  nominal_voltage:          {row: 1,  symbol: U_N,       unit: "V",          values: {"012B": 12,      "024B": 24,      "036B": 36,      "048B": 48}}
  terminal_resistance:      {row: 2,  symbol: R,         unit: "Ω",          values: {"012B": 0.6,     "024B": 1.2,     "036B": 2.8,     "048B": 4.4}, note: "as printed. The 024 B column's 1,2 Ω does not fit its own rows: k_M U_N/R - C_0 = 401 mNm against its printed M_H = 371 mNm, while M_H and tau_m fit R = 1,3 Ω (a misprint, or R rounded down); the workbook uses the printed 1.2 Ω"}
  efficiency_max:           {row: 4,  symbol: eta_max,   unit: "%",          values: {"012B": 81,      "024B": 81,      "036B": 81,      "048B": 82}}
  no_load_speed:            {row: 5,  symbol: n_0,       unit: "rpm",        values: {"012B": 7850,    "024B": 11300,   "036B": 11550,   "048B": 12200}}
  no_load_current:          {row: 6,  symbol: I_0,       unit: "A",          values: {"012B": 0.206,   "024B": 0.189,   "036B": 0.131,   "048B": 0.109}, note: "with shaft ø 4,0 mm"}
  stall_torque:             {row: 7,  symbol: M_H,       unit: "mNm",        values: {"012B": 291,     "024B": 371,     "036B": 379,     "048B": 401}}
  friction_torque_static:   {row: 8,  symbol: C_0,       unit: "mNm",        values: {"012B": 1.10,    "024B": 1.10,    "036B": 1.10,    "048B": 1.10}}
  friction_torque_dynamic:  {row: 9,  symbol: C_v,       unit: "mNm/rpm",    values: {"012B": 2.4e-4,  "024B": 2.4e-4,  "036B": 2.4e-4,  "048B": 2.4e-4}}
  speed_constant:           {row: 10, symbol: k_n,       unit: "rpm/V",      values: {"012B": 658,     "024B": 475,     "036B": 324,     "048B": 258}}
  back_emf_constant:        {row: 11, symbol: k_E,       unit: "mV/rpm",     values: {"012B": 1.521,   "024B": 2.107,   "036B": 3.089,   "048B": 3.877}}
  torque_constant:          {row: 12, symbol: k_M,       unit: "mNm/A",      values: {"012B": 14.52,   "024B": 20.12,   "036B": 29.50,   "048B": 37.02}}
  current_constant:         {row: 13, symbol: k_I,       unit: "A/mNm",      values: {"012B": 0.069,   "024B": 0.050,   "036B": 0.034,   "048B": 0.027}}
  slope_n_M_curve:          {row: 14, symbol: dn/dM,     unit: "rpm/mNm",    values: {"012B": 27,      "024B": 31,      "036B": 31,      "048B": 31}}
  terminal_inductance:      {row: 15, symbol: L,         unit: "µH",         values: {"012B": 96,      "024B": 194,     "036B": 427,     "048B": 678}}
  mechanical_time_constant: {row: 16, symbol: tau_m,     unit: "ms",         values: {"012B": 10,      "024B": 11,      "036B": 11,      "048B": 11}}
  rotor_inertia:            {row: 17, symbol: J,         unit: "gcm²",       values: {"012B": 34,      "024B": 34,      "036B": 34,      "048B": 34}}
  angular_acceleration_max: {row: 18, symbol: alpha_max, unit: "·10³rad/s²", values: {"012B": 86,      "024B": 109,     "036B": 111,     "048B": 118}}
  rated_torque:             {row: 29, symbol: M_e max,   unit: "mNm",        values: {"012B": 47.1,    "024B": 44.0,    "036B": 43.9,    "048B": 44.0}, note: "printed as 'Torque up to M_e max.', a recommended continuous value (footnotes: at 22 000 rpm; R_th2 reduced by 55 %), not a 'Rated torque' row"}
  rated_current:            {row: 30, symbol: I_e max,   unit: "A",          values: {"012B": 3.68,    "024B": 2.50,    "036B": 1.71,    "048B": 1.36}, note: "printed as 'Current up to I_e max.', a recommended continuous value (the same footnotes), not a 'Rated current (thermal limit)' row; the workbook's current limit (tasks.yaml limits.current_max_ratio) is a multiple of it"}
  thermal_resistance_winding_housing: {row: 19, symbol: R_th1, unit: "K/W", values: {"012B": 2.5,  "024B": 2.5,  "036B": 2.5,  "048B": 2.5}}
  thermal_resistance_housing_ambient: {row: 19, symbol: R_th2, unit: "K/W", values: {"012B": 6.3,  "024B": 6.3,  "036B": 6.3,  "048B": 6.3}}
  thermal_time_constant_winding:      {row: 20, symbol: tau_w1, unit: "s",  values: {"012B": 23,   "024B": 23,   "036B": 23,   "048B": 23}}
  thermal_time_constant_motor:        {row: 20, symbol: tau_w2, unit: "s",  values: {"012B": 1175, "024B": 1175, "036B": 1175, "048B": 1175}}
  winding_temperature_max:            {row: 21, symbol: T_max, unit: "°C",  values: {"012B": 125,  "024B": 125,  "036B": 125,  "048B": 125}, note: "the upper end of the printed operating temperature range (-30 ... +125 °C): the sheet prints no separate winding maximum"}
  ambient_temperature:                {symbol: T_amb, unit: "°C",           values: {"012B": 22,   "024B": 22,   "036B": 22,   "048B": 22}, note: "ASSUMPTION: FAULHABER gives its sheet values at 22 °C (the 4490 H sheet says so); this copy does not print it"}
  thermal_resistance_reduction_rated: {symbol: R_th2 reduction, unit: "%", values: {"012B": 55, "024B": 55, "036B": 55, "048B": 55}, note: "the footnote of the recommended values (rows 28-30): 'thermal resistance Rth 2 by 55% redu[ced]'"}
