"""The project's research studies, one folder each (``studies/README.md``).

Not part of the installed package: each study's script runs from the checkout's root as
``python -m studies.<name>.run``. Installed, this folder is ``mcepm.study_tables`` and holds
only the result tables that the figures read as data (``pyproject.toml``).
"""
