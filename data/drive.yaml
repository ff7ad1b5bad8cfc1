# The current-controlled drive (notebook 13): the small delays of the current
# loop and the tuning settings of the cascade.
source: >-
  Modelica Standard Library, Modelica.Electrical.Machines.Examples.ControlledDCDrives,
  Utilities/DriveDataDCPM.mo (Td = 0.5/fS inverter dead time, Tmf = 4 Td measurement
  filter, Tsigma = Td + Tmf; kpI = La/(2 Tsigma), TiI = Ta; Tsub = 2 Tsigma,
  kpw = J/(2 Tsub), Tiw = 4 Tsub), and A. Haumer, "Control of Electric Drives",
  Modelica Conference 2017 (the tutorial DriveControl.pdf shipped with the library).
values:
  switching_frequency:   {value: 20,  unit: "kHz", symbol: f_S, note: "ASSUMPTION: the PWM frequency of the tool's motor controller (battery-tool bridges run at about 10-40 kHz; FAULHABER's own controller frequency was not found). It sets T_sigma."}
  small_delay_periods:   {value: 2.5, unit: "",    symbol: T_sigma f_S, note: "Modelica DriveDataDCPM: T_sigma = Td + Tmf = 0.5/fS + 2/fS = 2.5/fS (dead time of the inverter plus the current measurement filter)"}
  symmetrical_optimum_a: {value: 2,   unit: "",    symbol: a, note: "the standard choice of the symmetrical optimum (Haumer 2017, and DriveDataDCPM: kpw = J/(2 Tsub), Tiw = 4 Tsub)"}
  peak_current_ratio:    {value: 800, unit: "%",   symbol: I_max/I_N, note: "ASSUMPTION: the tightening program's current limit, a short peak of 8 times the rated (thermal) current; 500 % (the report's limit) cannot reach 25 N m with the 4490 H 024 B (notebook 13 works it out for the motor in use); the heat is notebook 17's subject"}
