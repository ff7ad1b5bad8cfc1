# The tool body and the operator's hand (notebook 14): the reaction torque the
# operator feels at shut-off.
source: >-
  Report, 'Initial assumptions': the tool's chassis turns in the horizontal plane only,
  the battery's mass centre at r = 500 mm and the rest of the tool's at r = 250 mm from
  the spindle, 2.5 kg with the battery (data/tool.yaml). Hand-arm: Fridstrand and Sturk,
  "Model parameter estimation for a handheld nutrunner", KTH bachelor thesis, Stockholm
  2020: mean m = 2.31 kg, c = 103.45 kg/s, k = 2314.84 N/m (1-DOF mass-spring-damper,
  field data of an angled nutrunner).
values:
  battery_mass:   {value: 0.6,     unit: "kg",   note: "ASSUMPTION (the report gives no share): the 24 V, 2.5 Ah pack of data/battery.yaml, 6 Li-ion 18650 cells in series (its cells_in_series, 6S1P), with its case, plausible 0.4-0.8 kg"}
  battery_radius: {value: 500,     unit: "mm",   note: "report: the battery's mass centre from the spindle"}
  rest_radius:    {value: 250,     unit: "mm",   note: "report: the rest of the tool's mass centre from the spindle"}
  grip_radius:    {value: 250,     unit: "mm",   note: "ASSUMPTION: the hand grips the tool at the rest's mass centre; the thesis' linear values act there"}
  hand_mass:      {value: 2.31,    unit: "kg",   note: "KTH thesis mean: the hand-arm's effective mass at the grip"}
  hand_stiffness: {value: 2314.84, unit: "N/m",  note: "KTH thesis mean (Lin, Radwin and Richard 2003 report 1195-1721 N/m for pistol grips)"}
  hand_damping:   {value: 103.45,  unit: "kg/s", note: "KTH thesis mean"}
