# Technical specification of the tool the design aims at.
source: "Report, section 'System to be designed', Table 1: Technical specifications ITB-A61-50-10"
values:
  max_torque:     {value: 55,   unit: "Nm",  note: "Torque Max/Min (Nm) 55/10: the maximum"}
  min_torque:     {value: 10,   unit: "Nm",  note: "Torque Max/Min (Nm) 55/10: the minimum"}
  max_speed:      {value: 587,  unit: "rpm", note: "Maximum speed (rpm) at the output"}
  mass:           {value: 2.5,  unit: "kg",  note: "Weight with battery"}
  motor_power:    {value: 1500, unit: "W",   note: "Motor power as listed for the commercial tool"}
