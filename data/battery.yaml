# Battery pack of the tool (report section 11, eq. 55), and the cell data a
# pack model needs (notebook 17).  The report names only "a 2.5 Ah, 24 V
# battery"; the pack below is a 6S1P pack of 18650 power-tool cells.
source: >-
  Report, section 11: "a 2.5 Ah, 24 V battery" (voltage, capacity).
  Open-circuit voltage: Sony/Murata US18650VTC6 OCV(SOC) look-up table, repository
  derlucae98/US18650VTC6_OCV_SOC_Curve, file US18650VTC6_OCV_SOC_LUT.h (C/20 discharge and charge,
  averaged), points as printed there.  Cut-off: Samsung SDI INR18650-30Q specification v1.0
  ("discharge cut-off voltage 2.5V").  Cell DC resistance: independent pulse test of a Molicel
  P28A 18650 power-tool cell (tayvoy.com, 10 A / 20 s pulses).
values:
  voltage:  {value: 24,  unit: "V"}
  capacity: {value: 2.5, unit: "A*h"}
  cells_in_series: {value: 6, unit: "", note: "assumption: a 6S1P pack, 6 x 3.6 V = 21.6 V nominal, 25.2 V charged: the common reading of a '24 V' tool pack (7S would put 29 V on a 24 V motor). This is the pack of the report's 24 V winding; battery.cells_in_series scales the cell count with another motor's supply voltage"}
  ocv_state_of_charge: {value: [0.2, 1.0, 2.9, 5.3, 10.0, 15.1, 20.2, 25.3, 30.3, 40.1, 50.3, 60.1, 70.3, 80.0, 85.1, 90.2, 95.3, 98.0, 100.0], unit: "%", note: "state of charge of the table points (a 3.0 Ah cell's curve used for the 2.5 Ah pack: an assumption, the shape of one NMC power cell)"}
  ocv_cell_voltage: {value: [2.535, 2.760, 3.013, 3.146, 3.268, 3.351, 3.416, 3.505, 3.562, 3.662, 3.756, 3.840, 3.926, 4.037, 4.075, 4.091, 4.114, 4.138, 4.175], unit: "V", note: "open-circuit voltage of one cell at those states of charge"}
  cell_internal_resistance: {value: 18.6, unit: "mΩ", note: "DC resistance of one cell, mean over the discharge (the test gives 27.7 mΩ full, 17.2 mΩ at 40-60 % depth, 26.9 mΩ near empty); plausible range for power-tool 18650 cells 15-30 mΩ"}
  pack_connection_resistance: {value: 20, unit: "mΩ", note: "assumption, no source found: nickel strips, BMS MOSFETs, fuse and contacts of the pack; plausible range 10-40 mΩ"}
  cell_cutoff_voltage: {value: 2.5, unit: "V", note: "discharge cut-off of the cell datasheet; a tool's BMS often cuts earlier, 2.8-3.2 V per cell"}
