"""Data package: the xacro templates and YAML tables (installed as ``exo_pin.urdf``)."""
