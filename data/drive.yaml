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
# The digital drive (notebook 19): what the controller samples, how often, and how finely.
digital:
  current_samples_per_period: {value: 1,  unit: "", symbol: f_c/f_S, note: "ASSUMPTION: the current PI runs once per PWM period (single-update PWM, the current sampled at the centre of the period), the usual choice of a motor-control MCU; so f_c = f_S of the values above"}
  speed_divider:              {value: 4,  unit: "", symbol: f_c/f_w, note: "ASSUMPTION: the speed PI runs every 4th current period (5 kHz at f_S = 20 kHz): drives run the outer loop a few times slower than the inner one, to leave the processor time; the tool's own firmware is not known"}
  computation_delay_periods:  {value: 1,  unit: "", symbol: T_d/T, note: "ASSUMPTION: a command computed from the samples at t_k is applied at t_k+1 (one period of computation delay), the standard timing of a sampled drive whose computation takes most of a period"}
  encoder_counts:             {value: 4096, unit: "", symbol: N_enc, note: "ASSUMPTION: a 1024-line incremental encoder on the motor shaft read in quadrature (4 edges per line = 4096 counts per revolution), a common option of FAULHABER's 44xx and 35xx motors; the tool's own sensor is not known"}
  current_adc_bits:           {value: 12, unit: "", symbol: b_ADC, note: "ASSUMPTION: the 12-bit ADC of a motor-control MCU"}
  current_adc_full_scale:     {value: 125, unit: "%", symbol: I_FS/I_max, note: "ASSUMPTION: the current measurement reads +-125 % of the drive's current limit (the limit of 'values' above times the motor's rated current), headroom for the current loop's overshoot; the ADC's 2^b levels span -I_FS .. +I_FS"}
