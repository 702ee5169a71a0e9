"""The package's exception for invalid problem data: ProblemError.

Problems are dicts/JSON/YAML on disk and on the wire, validated on load: every error names
the offending field.
"""
from __future__ import annotations


class ProblemError(ValueError):
    """Invalid problem definition; the message names the field.

    A ValueError, so callers that catch ValueError catch it too.

    Parameters
    ----------
    message : str
        What is wrong, starting with the field's dotted path (e.g. "bounds.tf_s: ...").
    """
