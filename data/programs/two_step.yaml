# A two-step tightening program: a fast rundown to snug, then a slow final step
# to the target torque, shut off on the measured torque, then a brake.
source: >-
  Structure as in multi-step tightening controllers (Atlas Copco PF6000 documentation:
  rundown to snug, then the final step; final-step default 60 rpm). The numbers are this
  workbook's ASSUMPTIONS for the report's 25 N m M8 joint, each with its reason below.
name: two-step torque control
measurement:
  sample_rate: {value: 5,   unit: "kHz", note: "ASSUMPTION: the torque transducer's sample rate (tool controllers sample at 1-10 kHz)"}
  filter_time: {value: 0,   unit: "ms",  note: "no filter; a first-order filter of this time constant if set"}
  delay:       {value: 0.5, unit: "ms",  note: "ASSUMPTION: from the sample that reaches the target to the bridge switching off"}
steps:
  - name: rundown
    until: snug
    speed_ratio:  {value: 65,  unit: "%",   note: "of the supply's no-load speed at the output (about 300 rpm for the 4490 H 024 B): fast, with room to regulate; it follows the motor"}
    snug_torque:  {value: 2.5, unit: "Nm",  note: "snug: 10 % of the target (ISO 5393 measures from 10 %)"}
    torque_limit: {value: 5,   unit: "Nm",  note: "cross-thread check: NOK if the rundown torque exceeds it"}
    max_time:     {value: 5,   unit: "s",   note: "room for a slow motor's rundown of the joints' two free turns"}
  - name: final
    until: target_torque
    speed:         {value: 60,  unit: "rpm", note: "output speed, the PF6000 default"}
    target_torque: {value: 25,  unit: "Nm",  note: "the report's target"}
    angle_min:     {value: 5,   unit: "deg", note: "angle window from snug: a nut that seizes early is NOK"}
    angle_max:     {value: 720, unit: "deg", note: "angle window from snug: a stripped thread never reaches the target"}
    max_time:      {value: 3,   unit: "s"}
brake:
  mode: short_circuit
  duration: {value: 50, unit: "ms", note: "time the bridge shorts the motor before the run ends"}
