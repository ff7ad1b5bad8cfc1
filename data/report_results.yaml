# Every numeric result the report states, as printed (value and unit).
# These are the report's claims, NOT workbook results: notebooks and
# `python -m nutrunner_helpers report` compare the workbook's own computed
# values against them.
#
# Fields: section, figure, quantity, value and unit (as printed), si_unit
# (what the loader converts to), display_unit (what tables show),
# description, and explanation (the physics of the difference, shown when it
# differs).  A result is reproduced when the workbook's value, in the printed
# unit, lies within the report's printed precision: half a unit of the last
# significant printed digit (trailing zeros of a whole number, as in "680",
# are not significant).  A row may state a wider `tolerance` (absolute, in the
# printed unit) only together with a `tolerance_note` that says why.
source: "Report 'Analysis and design of an electric nut runner for tightening of bolted joints', sections 2-11; figure numbers as captioned"
results:
  no_load_current:
    section: "2.1"
    figure: "Fig. 8"
    quantity: "no-load current of the model at 24 V"
    value: 0.456
    unit: "A"
    si_unit: "A"
    display_unit: "A"
    description: "steady current of the simulated motor without load"
    explanation: >-
      With viscous friction only, the model's no-load current is Cv·omega/kM = {I0_model:.2f} A;
      the datasheet's {I0_sheet:.3f} A also carries the static friction C0 (I0 = (C0 + Cv n0)/kM =
      {I0_formula:.2f} A). {report:.3f} A is neither, and the stated model cannot reach it.
  peak_angular_acceleration:
    section: "2.2"
    figure: "Fig. 9"
    quantity: "peak angular acceleration, 24 V step"
    value: 170
    unit: "·10³rad/s²"
    si_unit: "rad/s^2"
    display_unit: "rad/s^2"
    description: "largest domega/dt of the models after the step"
    explanation: >-
      The inductance delays the current, so the model peaks at {workbook:.4g} rad/s², below the
      datasheet's alpha_max = M_H/J = {alpha_formula:.3g} rad/s², which assumes the full stall current
      at once. The report's {report:.3g} rad/s² lies {accel_report_pct:.1f} % below the model's peak:
      the closed form of the second-order step (notebook 02) gives the model's value, so the report's
      is a reading of its Figure 9, not a different model.
  no_load_speed:
    section: "2.3"
    figure: "Fig. 10"
    quantity: "no-load speed of the model at 24 V"
    value: 9700
    unit: "min⁻¹"
    si_unit: "rad/s"
    display_unit: "rpm"
    description: "the report says the model matches the datasheet's 9700 rpm 'exactly'"
    explanation: >-
      The model settles at kM·U/(kM·kE + R·Cv) = {w0_model:.1f} rad/s = {workbook:.0f} rpm,
      {n0_deficit_pct:.1f} % below {n0_sheet_rpm:.0f} rpm: it lacks C0, and the datasheet's
      n0 = (U_N - I0 R)/kE uses the measured I0. Not 'exact'.
  mechanical_time_constant:
    section: "2.3"
    figure: "Fig. 10"
    quantity: "mechanical time constant (63 % of the final speed)"
    value: 4.9
    unit: "ms"
    si_unit: "s"
    display_unit: "ms"
    description: "time to 63 % of the no-load speed after the 24 V step"
    explanation: ""
  speed_pi_peak_current:
    section: "3"
    figure: "Fig. 11"
    quantity: "peak current, PI speed control, 12 rad/s step"
    value: 7
    unit: "A"
    si_unit: "A"
    display_unit: "A"
    description: "largest current with P = 0.22, I = 6.46 (limit 500 % of 7.45 A)"
    explanation: ""
  speed_pi_peak_voltage:
    section: "3"
    figure: "Fig. 11"
    quantity: "peak voltage, PI speed control, 12 rad/s step"
    value: 5.7
    unit: "V"
    si_unit: "V"
    display_unit: "V"
    description: "largest controller voltage with P = 0.22, I = 6.46"
    explanation: >-
      The largest voltage this PI can ask for is P·r = {pi_kp:g}·{pi_ref:g} = {workbook:.2f} V, at
      t = 0; the integral then adds only I·∫e dt (a few mV) while the error dies in a few ms.
      {report:g} V would need P of about {pi_kp_for_report:.2f} V·s/rad.
  speed_pi_overshoot:
    section: "3"
    figure: "Fig. 11"
    quantity: "overshoot of the rotor speed"
    value: 0
    unit: "%"
    si_unit: ""
    display_unit: "%"
    description: "overshoot over the 12 rad/s reference"
    explanation: ""
  pole_1:
    section: "4.1"
    figure: "eq. (14)"
    quantity: "slow (dominant) pole of the motor"
    value: -221.2
    unit: "1/s"
    si_unit: "1/s"
    display_unit: "1/s"
    description: "root of eq. (13)"
    explanation: ""
  pole_2:
    section: "4.1"
    figure: "eq. (14)"
    quantity: "fast (electrical) pole of the motor"
    value: -2793.1
    unit: "1/s"
    si_unit: "1/s"
    display_unit: "1/s"
    description: "root of eq. (13)"
    explanation: ""
  gear_ratio:
    section: "5"
    figure: "eq. (20)"
    quantity: "total gear ratio n = 55 N m / stall torque"
    value: 20.87286
    unit: ""
    si_unit: ""
    display_unit: ""
    tolerance: 0.00001
    tolerance_note: >-
      printed as '20.87286...': the digits are truncated, not rounded, so the true value lies up to one unit of the last digit above them
    description: "smallest ratio that gives 55 N m at stall"
    explanation: ""
  stage_ratio:
    section: "5"
    figure: "eq. (21)"
    quantity: "ratio per planetary stage, sqrt(n)"
    value: 4.568683
    unit: ""
    si_unit: ""
    display_unit: ""
    tolerance: 0.000001
    tolerance_note: >-
      printed as '4.568683...': the digits are truncated, not rounded, so the true value lies up to one unit of the last digit above them
    description: "two equal stages"
    explanation: ""
  rundown_time_constant:
    section: "6.2"
    figure: "Fig. 18"
    quantity: "time constant of the drivetrain, 1 V step"
    value: 0.004
    unit: "s"
    si_unit: "s"
    display_unit: "ms"
    description: "63 % time of the output speed"
    explanation: ""
  rundown_output_speed:
    section: "6.2"
    figure: "Fig. 18"
    quantity: "saturated output speed, 1 V step"
    value: 0.86
    unit: "rad/s"
    si_unit: "rad/s"
    display_unit: "rad/s"
    description: "steady output-shaft speed per volt"
    explanation: ""
  rundown_output_speed_fig19:
    section: "6.2"
    figure: "Fig. 19"
    quantity: "output speed, 1 V step (Fig. 19 reading)"
    value: 0.9
    unit: "rad/s"
    si_unit: "rad/s"
    display_unit: "rad/s"
    description: "the same speed read off Fig. 19 as 'approximately 0.9'"
    explanation: ""
  rundown_motor_speed:
    section: "6.2"
    figure: "Fig. 19"
    quantity: "saturated motor speed, 1 V step"
    value: 18
    unit: "rad/s"
    si_unit: "rad/s"
    display_unit: "rad/s"
    description: "steady motor-side speed per volt"
    explanation: ""
  bare_motor_time_constant:
    section: "6.2"
    figure: "Fig. 18"
    quantity: "time constant of the bare motor (Task 1)"
    value: 0.005
    unit: "s"
    si_unit: "s"
    display_unit: "ms"
    description: "'the equivalent DC motor's mechanical time constant is 0.005 seconds'"
    explanation: ""
  bare_motor_output_speed:
    section: "6.2"
    figure: "Fig. 18"
    quantity: "bare motor speed over n, 1 V step"
    value: 1.98
    unit: "rad/s"
    si_unit: "rad/s"
    display_unit: "rad/s"
    description: "phi1'/n of the Task 1 motor without the drivetrain"
    explanation: ""
  rundown_settling_time:
    section: "6.2"
    figure: "Fig. 19"
    quantity: "time to reach the saturated speed (2 % band)"
    value: 0.023
    unit: "s"
    si_unit: "s"
    display_unit: "ms"
    comparison: upper_bound
    description: "'the initial acceleration ... occurs over less than 0.023 seconds' (an upper bound)"
    explanation: >-
      The report gives an upper bound, 'less than 0.023 s'; the model's 2 % settling time
      ({workbook:.1f} ms) would have to exceed it to contradict the claim.
  rundown_angle_speed_crossing:
    section: "6.2"
    figure: "Fig. 19"
    quantity: "time at which phi1 [rad] meets phi1' [rad/s], 1 V step"
    value: 1
    unit: "s"
    si_unit: "s"
    display_unit: "s"
    description: "'phi1 intersects phi1' at approximately one second' (numbers in rad and rad/s)"
    explanation: ""
  rundown_pi_ramp_error:
    section: "7"
    figure: "Fig. 20"
    quantity: "tracking error on the ramps"
    value: 2.3
    unit: "%"
    si_unit: ""
    display_unit: "%"
    description: "error at the end of a ramp, % of the flat speed, P = 1.2, I = 51"
    explanation: >-
      The report does not give its profile. The lag behind a ramp of slope rdot is
      rdot·(1/K_v + d_j/k_t) with K_v = I·G(0) = {Kv:.0f} 1/s: it scales with the slope, so
      {report:g} % means a ramp of about {ramp_time_for_report:.2f} s to the flat speed; ours takes
      {ramp_time:.2f} s.
  rundown_pi_flat_error:
    section: "7"
    figure: "Fig. 20"
    quantity: "tracking error on the flat section"
    value: 0
    unit: "%"
    si_unit: ""
    display_unit: "%"
    description: "error at the end of the flat section"
    explanation: ""
  screw_joint_stiffness:
    section: "8.1"
    figure: "eq. (41)"
    quantity: "rotational stiffness of the screw k_j"
    value: 4
    unit: "N*m/rad"
    si_unit: "N*m/rad"
    display_unit: "N*m/rad"
    description: "k_j = E A/L (p/2 pi)^2; printed as '4 Nm/rad^2' (a unit error: it is N m/rad)"
    explanation: >-
      E A/L (p/2π)² = {kj:.3f} N·m/rad; the report rounds it to {report:g} ({kj_rounding_pct:.1f} %
      high) and prints the unit as N·m/rad², but energy per rad² is N·m/rad.
  clamping_torque_24V:
    section: "8.3"
    figure: "Fig. 21"
    quantity: "steady-state torque at 24 V"
    value: 55
    unit: "Nm"
    si_unit: "N*m"
    display_unit: "N*m"
    description: "torque on the nut at rest with 24 V applied"
    explanation: ""
  clamping_angle:
    section: "8.3"
    figure: "eq. (49)"
    quantity: "clamping angle at 24 V"
    value: 13.75
    unit: "rad"
    si_unit: "rad"
    display_unit: "rad"
    description: "Delta phi2 = T/k_j"
    explanation: >-
      The model's stall torque is n kM U/R = {stall_out:.2f} N·m (it has no static friction
      C0) over k_j = {kj:.3f} N·m/rad: {phi24:.2f} rad. {report:g} rad is 55/4, with k_j rounded to 4.
  clamping_angle_revolutions:
    section: "8.3"
    figure: "eq. (49)"
    quantity: "clamping angle at 24 V in turns"
    value: 2.18
    unit: "rotations"
    si_unit: "rad"
    display_unit: "revolution"
    description: "the same angle in rotations"
    explanation: >-
      {phi24:.2f} rad is {phi24_turns:.2f} turns. Even the report's own
      13.75 rad is {report_angle_turns:.2f} turns, not {report:g}.
  clamp_p_peak_speed:
    section: "9.1"
    figure: "Fig. 22"
    quantity: "peak output speed, P control"
    value: 2.6
    unit: "rad/s"
    si_unit: "rad/s"
    display_unit: "rad/s"
    description: "P = 24/(3n): 24 V at standstill"
    explanation: ""
  clamp_pi_error:
    section: "9.2"
    figure: "Fig. 23"
    quantity: "output speed error, PI (I = 1200)"
    value: 0.53
    unit: "%"
    si_unit: ""
    display_unit: "%"
    tolerance: 0.017
    tolerance_note: >-
      the report derives 0.53 % from its held speed, printed as 2.984 rad/s (1 - 2.984/3 = 0.533 %); the ±0.0005 rad/s of that print is ±0.017 % of the 3 rad/s reference
    description: "steady error left by the PI against the rising spring torque"
    explanation: ""
  clamp_pi_speed:
    section: "9.2"
    figure: "Fig. 23 / K_pf = 3/2.984"
    quantity: "output speed held by the PI"
    value: 2.984
    unit: "rad/s"
    si_unit: "rad/s"
    display_unit: "rad/s"
    description: "the speed the prefilter 3/2.984 corrects for"
    explanation: ""
  prefilter_gain:
    section: "9.2"
    figure: "Fig. 24"
    quantity: "prefilter gain K_pf = reference / held speed"
    value: 1.0067
    unit: ""
    si_unit: ""
    display_unit: ""
    description: "the report writes K_pf = 3/2.984 and prints 1.0067"
    explanation: >-
      3/2.984 = {kpf_from_report:.4f}, not the printed {kpf_printed:g}; the model's PI holds
      {pi_speed:.3f} rad/s, so K_pf = {workbook:.4f}.
  prefilter_kp:
    section: "9.2"
    figure: "Fig. 24"
    quantity: "proportional gain with prefilter, P/K_pf"
    value: 0.381
    unit: "V*s/rad"
    si_unit: "V*s/rad"
    display_unit: "V*s/rad"
    description: "P = 24/(3n) divided by K_pf so that the start stays at 24 V"
    explanation: ""
  clamp_prefilter_error:
    section: "9.2"
    figure: "Fig. 24"
    quantity: "output speed error, PI with prefilter (report's gains)"
    value: 0
    unit: "%"
    si_unit: ""
    display_unit: "%"
    description: "P = 0.381, I = 1200, K_pf = 1.0067"
    explanation: >-
      With the printed K_pf = {kpf_printed:g} the speed settles {pf_speed_error:.2f} % above the
      reference: the gain is {kpf_excess_pct:.2f} % too high. With {kpf_model:.4f} the error is 0.0 %.
  stress_25Nm:
    section: "10.1"
    figure: "Fig. 25"
    quantity: "screw stress at the 25 N m stop, no friction"
    value: 2000
    unit: "MPa"
    si_unit: "Pa"
    display_unit: "MPa"
    description: "sigma = F/A with F = k_s p/(2 pi) phi2"
    explanation: ""
  angle_25Nm:
    section: "10.1"
    figure: "Fig. 25"
    quantity: "output angle at the 25 N m stop, no friction"
    value: 5.1
    unit: "rad"
    si_unit: "rad"
    display_unit: "rad"
    description: "clamping angle when the output torque reaches 25 N m"
    explanation: >-
      At the stop the output torque carries the screw spring and the joint damping,
      T = k_j phi2 + d_j phi2', so phi2 = (T - d_j phi2')/k_j = {workbook:.3f} rad with
      k_j = {kj:.3f} N·m/rad. With the report's rounded k_j = 4 N·m/rad the same balance gives
      {angle_kj_report:.3f} rad, which prints as {report:g}.
  aim_torque_yield:
    section: "10.1"
    figure: ""
    quantity: "aim torque that just reaches yield, no friction"
    value: 11
    unit: "Nm"
    si_unit: "N*m"
    display_unit: "N*m"
    description: "stop torque at which sigma = 640 MPa"
    explanation: ""
  stress_25Nm_friction:
    section: "10.2"
    figure: "Fig. 25"
    quantity: "screw stress at the 25 N m stop, mu = 0.1"
    value: 680
    unit: "MPa"
    si_unit: "Pa"
    display_unit: "MPa"
    description: "with Coulomb thread friction mu F r_s"
    explanation: ""
  angle_25Nm_friction:
    section: "10.2"
    figure: "Fig. 25"
    quantity: "output angle at the 25 N m stop, mu = 0.1"
    value: 1.7
    unit: "rad"
    si_unit: "rad"
    display_unit: "rad"
    description: "clamping angle with friction"
    explanation: ""
  aim_torque_friction:
    section: "10.3"
    figure: ""
    quantity: "aim torque that keeps the stress just below 640 MPa, mu = 0.1"
    value: 23.8
    unit: "Nm"
    si_unit: "N*m"
    display_unit: "N*m"
    description: "printed as 'T_aim = 23.8 MPa' (a unit error: a torque)"
    explanation: >-
      The stress reaches the yield at a {aim_fric:.2f} N·m stop, so {T_final:g} N·m is
      {aim_excess_pct:.1f} % too high to stay below yield; and a torque is not in MPa.
  stress_aim_friction:
    section: "10.3"
    figure: ""
    quantity: "screw stress at the 23.8 N m stop, mu = 0.1"
    value: 630
    unit: "MPa"
    si_unit: "Pa"
    display_unit: "MPa"
    description: "the report says 'close to yielding but below'"
    explanation: >-
      At a {T_final:g} N·m stop the model's screw carries {sigma_final_MPa:.0f} MPa, against the
      640 MPa yield: the stress grows by about {dsigma_dT_MPa:.0f} MPa per N·m of stop torque, and
      {report:g} MPa would need a stop near {T_for_report_sigma:.1f} N·m.
  twist_load_side:
    section: "10.4"
    figure: ""
    quantity: "transmission twist at the end, load side, phi1/n - phi2"
    value: 0.0147
    unit: "rad"
    si_unit: "rad"
    display_unit: "rad"
    description: "twist of the elastic gears when the 23.8 N m target is reached"
    explanation: >-
      The gears carry the output torque, so the twist is about T/k_t = {T_final:g}/{kt:g} =
      {T_over_kt:.3f} rad; {report:g} rad would carry only {report_twist_torque:.1f} N·m through k_t.
  twist_motor_side:
    section: "10.4"
    figure: ""
    quantity: "transmission twist at the end, motor side, phi1 - n phi2"
    value: 0.308
    unit: "rad"
    si_unit: "rad"
    display_unit: "rad"
    description: "the same twist seen on the motor side (n times the load side)"
    explanation: >-
      n times the load-side twist: {n:.2f}·{twist_out:.4f} = {workbook:.3f} rad. The report's
      pair is consistent with itself (ratio {report_twist_ratio:.2f}) but carries less than half the torque.
  clamping_energy:
    section: "11"
    figure: "Fig. 26"
    quantity: "electrical energy of one clamping, eq. (54)"
    value: 11.8
    unit: "mWh"
    si_unit: "J"
    display_unit: "mWh"
    description: "int V i dt over the clamping phase (final settings: mu = 0.1, 23.8 N m, prefilter PI)"
    explanation: >-
      The copper loss alone is {copper_mWh:.1f} mWh: holding the final torque needs T/(n kM) =
      {i_end:.0f} A in R = {R:g} Ω, and the start draws {U_max:g} V/R = {i_start:.0f} A. With eq. (52) the
      model uses {energy_ratio:.1f} times the report's energy; the split closes the balance to {residual_rel:.0e}.
  nuts_per_charge:
    section: "11"
    figure: "eq. (55)"
    quantity: "nuts per battery charge, 24 V 2.5 Ah"
    value: 2542
    unit: ""
    si_unit: ""
    display_unit: ""
    description: "battery energy over twice the clamping energy"
    explanation: >-
      Eq. (55) with the model's clamping energy, {energy_ratio:.1f} times the report's: the nuts
      scale as 1/E.
