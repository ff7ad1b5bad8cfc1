"""Loading: ``data/`` to immutable SI parameter objects, the only layer that reads a file.

``units`` (the restricted unit grammar and conversions), ``schema`` (the declared
schema of every data file, the guarded YAML reader and its printed view,
``validate_model``, ``ParameterError``), ``precision`` (the one printed-precision
function, half a unit of the last printed digit), ``parameters`` (the loaders,
``load_parameters`` and friends, ``quantity_to_si``, and ``DATA_DIR``) and
``programs`` (a tightening program's file read into SI and checked).
``load_parameters`` reads every file a model needs once and checks them together
(cross-file rules included); models and studies take what they need from it.
The lowest layer: it imports no other subpackage of ``nutrunner_helpers``, only
the standard library and third-party packages (pint, PyYAML, pydantic).
"""
