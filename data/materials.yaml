# Material constants the models need that no datasheet of the tool prints.
source: >-
  Hioki RM3545 resistance meter, instruction manual, Appendix 4 "Temperature Correction (TC) Function",
  citing the Handbook for Electronics, Information and Communication Engineers (IEICE): "the temperature
  coefficient of international standard annealed copper is 3930 ppm/°C at 20°C" (the IACS value of
  IEC 60028).
values:
  copper_temperature_coefficient: {value: 3930, unit: "ppm/°C", note: "annealed copper at the reference temperature below; the same handbook table gives 3810-3970 ppm/°C for annealed wire, and the Modelica Standard Library uses 3920 ppm/K: a 0.25 % spread in alpha, below 0.1 K in any result here"}
  copper_reference_temperature: {value: 20, unit: "°C", note: "the temperature at which the coefficient above is stated"}
