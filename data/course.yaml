# The course's choices: which motor the notebooks, the report and the commands
# use.  A motor is named SERIES-WINDING, the series being a file of
# data/motors/ (4490H.yaml -> 4490H) and the winding one of its variants,
# e.g. 4490H-024B; a bare winding (024B) means the default motor's series.
# The environment variable NUTRUNNER_MOTOR overrides default_motor, e.g.
#   NUTRUNNER_MOTOR=3564K-036B jupyter lab notebooks/00_index.ipynb
source: "Course setting (not a datasheet): the motor of the report, Faulhaber 4490 H 024 B"
default_motor: "4490H-024B"
report_motor:  "4490H-024B"   # the motor the report's stated results were computed for
