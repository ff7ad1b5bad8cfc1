"""Tools: what works on the workbook as a whole.

``edition`` (the student and teacher editions), ``website`` (the executed
notebooks as a static site; named so as not to shadow the standard library's
``site``) and ``bench`` (solver and slider timings; ``python -m
nutrunner_helpers.bench`` runs it).  The top layer: it may import every other
subpackage.  The command line (``nutrunner_helpers/__main__.py``) sits above it.
"""
