"""Case files: the key schema, fidelity presets, overrides, validation and resolution, errors.

``load_case(path, overrides)`` and ``resolve_case(dict)`` give a validated, resolved
:class:`Case`; a bad key or value raises :class:`CaseError` naming it (one line). Modules by
job: schema (one :class:`Key` per case key, and the per-key checks), presets, formulas,
overrides (``--set``), model (the Case dataclasses), resolve (cross-key rules and derived
quantities), materials, errors. docs/cases.md is the reference, written from the schema.
"""

from coupling.case.errors import CaseError, CaseFileError
from coupling.case.formulas import (ASSUMED_PARTICLE_STEPS_PER_S, STEP_FLOOR_S, MIN_STEPS_PER_CONTACT, hertz_contact_time,
                                    min_steps_per_contact, run_time_step)
from coupling.case.model import (IDENTITY_IGNORED, AcousticSettings, Case, Container, DemSettings, Drive, Particles,
                                 ThermalSettings)
from coupling.case.overrides import OverrideError, apply_overrides, parse_override
from coupling.case.presets import ACOUSTIC_PRESETS, FIDELITY_PRESETS
from coupling.case.resolve import cuda_device_count, is_safe_name, load_case, read_packing, resolve_case
from coupling.case.schema import FIDELITY_CHOICES, KEYS, MAX_TIME_STEP_FRACTION, PHYSICS_CHOICES, SECTIONS, Key

__all__ = ["ACOUSTIC_PRESETS", "ASSUMED_PARTICLE_STEPS_PER_S", "STEP_FLOOR_S", "AcousticSettings", "Case", "CaseError", "CaseFileError",
           "Container", "DemSettings", "Drive", "FIDELITY_CHOICES", "FIDELITY_PRESETS", "IDENTITY_IGNORED", "KEYS", "Key",
           "MAX_TIME_STEP_FRACTION", "MIN_STEPS_PER_CONTACT", "OverrideError", "PHYSICS_CHOICES", "Particles", "SECTIONS",
           "ThermalSettings", "apply_overrides", "cuda_device_count", "hertz_contact_time", "is_safe_name", "load_case",
           "min_steps_per_contact", "parse_override", "read_packing", "resolve_case", "run_time_step"]
