"""The transfer problem definition: one plain-data type for the whole pipeline.

Problems are dicts/JSON/YAML on disk and on the wire, validated on load: every error names
the offending field.
"""
from __future__ import annotations


class ProblemError(ValueError):
    """Invalid problem definition; the message names the field."""
