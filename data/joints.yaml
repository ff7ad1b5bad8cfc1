# The joints a tightening program is run on (notebook 14).  After head contact
# (the snug angle) the torque rises with the angle turned; part of that rate is
# friction (it holds the nut when it stops, and turns sign if it turns back).
source: >-
  m8: the report's M8 8.8 screw (data/screw.yaml: k_j from E A/L0 and the pitch, thread
  friction mu r_s k_s p/(2 pi)). hard and soft: the test joints of ISO 5393 (rotary tools
  for threaded fasteners, performance test method), as described in tool vendors'
  manuals: hard = 30 degrees from snug to the target torque, soft = 360 degrees in the
  2017 edition (720 degrees in the 1994 edition; the 2017 one is used here).
m8:
  prevailing_torque: {value: 0.2, unit: "Nm",  note: "ASSUMPTION: a free-running nut on a clean thread, plausible 0.05-0.5 N m"}
  snug_angle:        {value: 2,   unit: "rev", note: "ASSUMPTION: two turns of free rundown before the head seats"}
  damping:           {value: 0,   unit: "Nm*s/rad", note: "the report's d_j = 1.5 N m s/rad is a lumped loss of its clamping phase (notebook 13 keeps it there); at rundown speeds it would be a 20-50 N m brake, so the program's joints leave it out"}
hard:
  prevailing_torque: {value: 0.2, unit: "Nm",  note: "ASSUMPTION, as for m8"}
  snug_angle:        {value: 2,   unit: "rev", note: "ASSUMPTION, as for m8"}
  angle_to_target:   {value: 30,  unit: "deg", note: "ISO 5393 hard joint: the target torque 30 degrees after snug"}
  friction_share:    {value: 0.85, unit: "",   note: "ASSUMPTION: the share of the torque rate that is thread and head friction (VDI 2230: 85-90 % of a tightening torque goes into friction; plausible 0.8-0.9)"}
  damping:           {value: 0,   unit: "Nm*s/rad", note: "a stack of Belleville washers: no viscous term"}
soft:
  prevailing_torque: {value: 0.2, unit: "Nm",  note: "ASSUMPTION, as for m8"}
  snug_angle:        {value: 2,   unit: "rev", note: "ASSUMPTION, as for m8"}
  angle_to_target:   {value: 360, unit: "deg", note: "ISO 5393:2017 soft joint: 360 degrees from snug to the target (720 degrees in ISO 5393:1994)"}
  friction_share:    {value: 0.85, unit: "",   note: "ASSUMPTION, as for hard"}
  damping:           {value: 0,   unit: "Nm*s/rad", note: "as for hard"}
