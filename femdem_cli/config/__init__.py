"""Pydantic config models (one module per experiment kind) and the YAML loader."""
