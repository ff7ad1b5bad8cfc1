# Settings of each task of the report: inputs, references, limits and the
# controller gains the report used.  Results are NOT here: they are computed.
# A value is either written as a number with its unit ({value: 12, unit: V}),
# and then used as stated, or taken from the motor datasheet for the selected
# winding ({from: motor.nominal_voltage}), so that the 036B runs at its 36 V.
# MOTOR-DEPENDENT: every {from: motor.*} value, the current limit (a ratio of the
# motor's rated current), and in the code the gear ratio n = tool max_torque / M_H
# and the P of eq. (50), u_max/(r n).  The gains below are the report's, tuned for
# its 4490 H 024 B: another motor keeps them as stated (retune them with the sliders).
source: "Report, sections 1-11 (task statements and the gains the report chose)"
limits:
  voltage_min:       {value: 0,   unit: "V",  note: "no reverse polarity (section 7)"}
  voltage_max:       {from: motor.nominal_voltage, note: "the supply: the selected winding's nominal voltage (24 V for the 024B, the battery's)"}
  current_max_ratio: {value: 500, unit: "%",  note: "of the datasheet's rated current (section 3)"}
motor_step:            # sections 1-2
  voltage: {from: motor.nominal_voltage, note: "a step of the winding's nominal voltage"}
  t_end:   {value: 60,  unit: "ms"}
speed_pi:              # section 3: PI on the rotor speed, sensor on the rotor
  reference: {value: 12,   unit: "rad/s"}
  kp:        {value: 0.22, unit: "V*s/rad",  note: "P = 0.22"}
  ki:        {value: 6.46, unit: "V/rad",    note: "I = 6.46"}
  t_end:     {value: 0.3,  unit: "s"}
rundown_step:          # section 6: open-loop 1 V step on the two-inertia model
  voltage: {value: 1,   unit: "V"}
  t_end:   {value: 1.2, unit: "s"}
rundown_pi:            # section 7: PI on the motor-side speed, reference scaled by n
  kp: {value: 1.2, unit: "V*s/rad", note: "P = 1.2"}
  ki: {value: 51,  unit: "V/rad",   note: "I = 51"}
  # The report does not give its velocity profile.  This one is ours: a
  # rundown of an M8 nut at 10 rad/s (95 rpm) at the output.  It stays below
  # both limits of the tool: the joint damping d_j = 1.5 N m s/rad needs
  # d_j*omega2/(n*kM) = 30 A of motor current at 10 rad/s, so the 500 % current
  # limit (37 A) caps a steady rundown at about 12.5 rad/s, and the 24 V supply
  # at about 20 rad/s.  Angle run down: 10 rad/s * (0.2 s + 1.0 s) = 12 rad,
  # about 1.9 turns of the nut.  These caps are the 4490 H 024 B's; for another
  # motor tasks.rundown_speed_caps derives them, and a profile out of its reach
  # is flagged as infeasible (notebook 07).
  profile_time:  {value: [0, 0.2, 1.2, 1.4, 1.6], unit: "s"}
  profile_speed: {value: [0, 10,  10,  0,   0],   unit: "rad/s", note: "output-shaft speed"}
clamping_open_loop:    # section 8: 24 V on the clamping model, steady state
  voltage: {from: motor.nominal_voltage, note: "the winding's nominal voltage"}
clamping_control:      # section 9: hold 3 rad/s at the output until the torque target
  reference:     {value: 3,    unit: "rad/s", note: "output-shaft speed"}
  target_torque: {value: 25,   unit: "Nm"}
  ki_pi:         {value: 1200, unit: "V/rad",   note: "I = 1200 (P = 24/(3n) kept)"}
  kp_prefilter:  {value: 0.381, unit: "V*s/rad", note: "P = 0.381 with the prefilter"}
  ki_prefilter:  {value: 1200,  unit: "V/rad",   note: "I = 1200 with the prefilter"}
  prefilter_gain: {value: 1.0067, unit: "",      note: "K_pf = 1.0067 as printed"}
  t_max:         {value: 3.0,  unit: "s", note: "give up if the target is not reached by then (25 N m without friction takes about 1.8 s at 3 rad/s)"}
stress_friction:       # section 10
  target_torque_first: {value: 25,   unit: "Nm"}
  target_torque_final: {value: 23.8, unit: "Nm", note: "printed as '23.8 MPa' in section 10.3"}
energy:                # section 11
  phases_per_clamping: {value: 2, unit: "", note: "rundown + alignment assumed to cost as much as clamping (eq. 55)"}
heat:                  # notebook 17: the motor's heat over a shift (beyond the report)
  rated_r_th2_reduction: {from: motor.thermal_resistance_reduction_rated, note: "the datasheet's note on its rated values (4490 H: 'Rated values are calculated ... at a 22°C ambient temperature. The R_th2 value has been reduced by 25%'): a partly heat-sunk housing; it follows the motor"}
  tool_r_th2_reduction:  {value: 0, unit: "%", note: "assumption: the motor inside a hand tool's housing sheds no more heat than hanging in still air (the sheet's R_th2 as printed); plausible 0-25 %, a fan or a metal gear case would reduce it"}
  rates:          {value: [1, 2, 3, 4], unit: "1/minute", note: "tightening rates shown over one hour"}
  horizon:        {value: 1, unit: "h", note: "the hour the figure shows"}
  shift_duration: {value: 8, unit: "h", note: "assumption: the report's battery charge (eq. 55) spent in one working shift; plausible 4-8 h"}
  soc_points:     {value: [100, 80, 60, 40, 20, 10, 5, 2], unit: "%", note: "states of charge at which a tightening from the pack is simulated (24 points change the count by 0.2 %)"}
  exercise_ambient_temperature: {value: 40, unit: "°C", note: "notebook 17's exercise: a hot workshop"}
