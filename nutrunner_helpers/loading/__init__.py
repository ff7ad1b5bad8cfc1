"""Loading: ``data/`` to immutable SI parameter objects.

``units`` (the restricted unit grammar and conversions), ``schema`` (the declared
schema of every data file, the guarded YAML reader, ``ParameterError``) and
``parameters`` (the loaders, ``load_parameters`` and friends, and ``DATA_DIR``).
The lowest layer: it imports no other subpackage of ``nutrunner_helpers``, only
the standard library and third-party packages (pint, PyYAML, pydantic).
"""
