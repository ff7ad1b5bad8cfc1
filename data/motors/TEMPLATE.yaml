# TEMPLATE of a motor datasheet for the workbook.  Copy it to
# data/motors/<SERIES>.yaml (the file's name is the series part of the motor's
# name: 3564K.yaml -> 3564K-036B), fill in one column per winding, and delete
# the rows your sheet does not print if they are optional.  This file itself is
# never loaded as a motor.
#
# Rules (docs: data/ in README.md):
# - copy every value AS PRINTED, with the unit as printed ("mNm", "min⁻¹",
#   "rpm", "mV/min⁻¹", "gcm²", "·10³rad/s²" are understood); decimal commas
#   become points, "2,4·10-4" becomes 2.4e-4;
# - `source:` names the manufacturer, the datasheet's title, its edition or
#   date and where you read it;
# - a value that is not as printed (an assumption, or a row printed under
#   another name) says so in the row's `note`.
#
# REQUIRED rows: a missing one stops loading with a ParameterError that names
# the row and what uses it.  OPTIONAL rows are shown when present.
# The comments say where a Faulhaber-style sheet prints each row (maxon
# sheets use other names: "nominal" for rated, "speed/torque gradient" for the
# slope; maxon prints no C_0 and C_v, see the note at friction_torque_static).
source: "MANUFACTURER, 'TITLE OF THE DATASHEET', edition DATE, read at URL"
series: "SERIES"
variants: ["W1"]                 # the windings (columns) you copy, e.g. ["024B", "036B"]
default_variant: "W1"
rows:
  # -- required -----------------------------------------------------------------------------------------
  nominal_voltage:          {row: 1,  symbol: U_N,       unit: "V",          values: {"W1": 0}}  # "Nominal voltage": the supply of every task
  terminal_resistance:      {row: 2,  symbol: R,         unit: "Ω",          values: {"W1": 0}}  # "Terminal resistance, phase-phase": the motor model
  no_load_speed:            {row: 4,  symbol: n_0,       unit: "min⁻¹",      values: {"W1": 0}}  # "No-load speed": the datasheet check (notebook 02)
  no_load_current:          {row: 5,  symbol: I_0,       unit: "A",          values: {"W1": 0}}  # "No-load current": the datasheet check (notebook 02)
  stall_torque:             {row: 6,  symbol: M_H,       unit: "mNm",        values: {"W1": 0}}  # "Stall torque": the gear ratio n = tool max torque / M_H (notebook 05)
  friction_torque_static:   {row: 7,  symbol: C_0,       unit: "mNm",        values: {"W1": 0}}  # "Friction torque, static": datasheet check; maxon: none printed, write 0 and say so in a note
  friction_torque_dynamic:  {row: 8,  symbol: C_v,       unit: "mNm/min⁻¹",  values: {"W1": 0}}  # "Friction torque, dynamic": the motor model's viscous friction
  speed_constant:           {row: 9,  symbol: k_n,       unit: "min⁻¹/V",    values: {"W1": 0}}  # "Speed constant": exercise of notebook 02
  back_emf_constant:        {row: 10, symbol: k_E,       unit: "mV/min⁻¹",   values: {"W1": 0}}  # "Back-EMF constant": the motor model
  torque_constant:          {row: 11, symbol: k_M,       unit: "mNm/A",      values: {"W1": 0}}  # "Torque constant": the motor model
  terminal_inductance:      {row: 14, symbol: L,         unit: "μH",         values: {"W1": 0}}  # "Terminal inductance, phase-phase": the motor model
  mechanical_time_constant: {row: 15, symbol: tau_m,     unit: "ms",         values: {"W1": 0}}  # "Mechanical time constant": datasheet check (notebooks 02, 04)
  rotor_inertia:            {row: 16, symbol: J,         unit: "gcm²",       values: {"W1": 0}}  # "Rotor inertia": the motor model and J_1 = rotor + gears (notebook 06)
  angular_acceleration_max: {row: 17, symbol: alpha_max, unit: "·10³rad/s²", values: {"W1": 0}}  # "Angular acceleration": datasheet check (notebook 02)
  rated_current:            {row: 32, symbol: I_N,       unit: "A",          values: {"W1": 0}}  # "Rated current (thermal limit)": the current limit, limits.current_max_ratio × I_N
  # -- optional: shown in the datasheet tables -------------------------------------------------------------
  efficiency_max:           {row: 3,  symbol: eta_max,   unit: "%",          values: {"W1": 0}}  # "Efficiency, max."
  current_constant:         {row: 12, symbol: k_I,       unit: "A/mNm",      values: {"W1": 0}}  # "Current constant"
  slope_n_M_curve:          {row: 13, symbol: dn/dM,     unit: "min⁻¹/mNm",  values: {"W1": 0}}  # "Slope of n-M curve"
  rated_torque:             {row: 31, symbol: M_N,       unit: "mNm",        values: {"W1": 0}}  # "Rated torque" (rated values for continuous operation)
  rated_speed:              {row: 33, symbol: n_N,       unit: "min⁻¹",      values: {"W1": 0}}  # "Rated speed"
  # -- optional: used by notebook 17 (the motor's temperature); keys declared by that notebook's schema rows --
  thermal_resistance_winding_housing: {row: 18, symbol: R_th1,  unit: "K/W", values: {"W1": 0}}  # "Thermal resistance" R_th1 (winding-housing)
  thermal_resistance_housing_ambient: {row: 18, symbol: R_th2,  unit: "K/W", values: {"W1": 0}}  # "Thermal resistance" R_th2 (housing-ambient)
  thermal_time_constant_winding:      {row: 19, symbol: tau_w1, unit: "s",   values: {"W1": 0}}  # "Thermal time constant" tau_w1 (winding)
  thermal_time_constant_motor:        {row: 19, symbol: tau_w2, unit: "s",   values: {"W1": 0}}  # "Thermal time constant" tau_w2 (motor)
  winding_temperature_max:            {row: 20, symbol: T_max,  unit: "degC", values: {"W1": 0}} # "Operating temperature range ... winding, max. permissible"
  ambient_temperature:                {symbol: T_amb,           unit: "degC", values: {"W1": 0}} # the ambient of the rated values ("values at 22°C"), an absolute temperature like the row above
  thermal_resistance_reduction_rated: {symbol: R_th2 reduction, unit: "%", values: {"W1": 0}}  # optional, used by notebook 17: the footnote of the rated values, e.g. "R_th2 reduced by 25 %" (the housing partly heat-sunk)
