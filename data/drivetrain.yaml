# Two-inertia drivetrain of the nutrunner (report section 6).
source: >-
  Report, 'Initial assumptions' (k_t, d_t, d_j) and section 6.1, eq. (22)-(23)
  (J1, J2).  J1 and J2 are the report's own numbers: the drawings it computed
  them from are not available, so they cannot be re-derived here.  J1 depends
  on the motor: the loader takes the selected motor's rotor inertia plus the
  gears' share, input_inertia - rotor_inertia_in_input_inertia.
values:
  transmission_stiffness:  {value: 739,       unit: "Nm/rad",   symbol: k_t, note: "planetary stages, seen from the output side"}
  transmission_damping:    {value: 1.5,       unit: "Nm*s/rad", symbol: d_t, note: "relative damping across the gears, output side"}
  joint_damping:           {value: 1.5,       unit: "Nm*s/rad", symbol: d_j, note: "absolute linear friction in the screw/nut joint"}
  input_inertia:           {value: 13.567e-6, unit: "kg*m^2",   symbol: J_1, note: "the report's J_1 for the 4490 H: rotor + first gear + input shaft + J_g2/n1^2, eq. (22); unit not printed in the report, kg m^2 implied. MOTOR-DEPENDENT: the J_1 used is the selected motor's rotor_inertia + (this - rotor_inertia_in_input_inertia)"}
  rotor_inertia_in_input_inertia: {value: 130, unit: "gcm²",  symbol: J_rotor, note: "the 4490 H rotor inertia (its datasheet row 16) that the report's J_1 contains. The gears' share left, 0.567e-6 kg m^2, is ASSUMED to be the same for another motor: its J_g2/n1^2 part would change with the stage ratio n1 (the drawings that would tell are not available); plausible range for the share 0.3e-6 to 1.5e-6 kg m^2"}
  output_inertia:          {value: 2.426e-6,  unit: "kg*m^2",   symbol: J_2, note: "output shaft, eq. (23); unit not printed in the report, kg m^2 implied"}
  pressure_angle:          {value: 20,        unit: "deg",      symbol: alpha_n, note: "the planetary gears' tooth profile: the standard 20 degree involute (ISO 53), assumed, since the report names none; sets the undercut limit 2/sin^2(alpha_n)"}
