"""Scenario files and run parameters: loading, validation, dispersions and requirements."""
