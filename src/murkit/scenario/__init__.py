"""Scenario files: strict YAML loading and the schemas of the scenario kinds (spec 00, "Scenario files")."""
