# Battery pack of the tool (report section 11, eq. 55).
source: "Report, section 11: a 2.5 Ah, 24 V battery"
values:
  voltage:  {value: 24,  unit: "V"}
  capacity: {value: 2.5, unit: "A*h"}
