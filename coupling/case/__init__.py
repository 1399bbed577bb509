"""Case files: the key schema, validation and resolution, overrides, materials, errors.

``load_case(path, overrides)`` and ``resolve_case(dict)`` give a validated, resolved
:class:`Case`; a bad key or value raises :class:`CaseError` naming it (one line).
"""

from coupling.case.errors import CaseError, CaseFileError
from coupling.case.resolve import (FIDELITY_CHOICES, IDENTITY_IGNORED, PHYSICS_CHOICES, Case, apply_overrides,
                                   load_case, parse_override, resolve_case)

__all__ = ["Case", "CaseError", "CaseFileError", "FIDELITY_CHOICES", "IDENTITY_IGNORED", "PHYSICS_CHOICES",
           "apply_overrides", "load_case", "parse_override", "resolve_case"]
