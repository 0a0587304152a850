"""File formats at murkit's edge: the strict YAML reader, plausibility bounds and the schema base.

Modules
-------
yaml_io
    Reading YAML files strictly (YAML 1.2, no tags or aliases, duplicate keys refused, size and depth bounded).
schema_errors
    Mapping schema errors to the file's dotted keys (one mapper for every schema).
limits
    Plausibility bounds (plain numbers) shared by every file and by the core's own checks.
schema
    The strict pydantic base of every schema, its bounded field types, and the defaults read from dataclasses.

The core (kinematics up to the simulator) imports only :mod:`~murkit.formats.limits`, which loads neither
pydantic nor the YAML reader.
"""
