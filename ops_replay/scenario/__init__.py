"""The validated scenario: one TOML file, checked once by :func:`load_scenario`.

Every table is a frozen pydantic model that forbids unknown keys; numbers are strict (a string
where a number is expected is an error, an integer where a float is expected is fine). Any
problem becomes a :class:`~ops_replay.errors.ScenarioError` with one line naming the file, the
field and what was expected::

    scenarios/bad/negative_sigma.toml: navigation.ins.position_sigma_m: expected a number >= 0
    (got -200.0)

The modules:

- :mod:`.fields`      the field types, shared validators, base table and file-level fields;
- :mod:`.pslv_coast`  the PSLV-C25 coast/flight schema (:class:`Scenario`);
- :mod:`.kalpana`     the KALPANA-1 launch-window schema;
- :mod:`.pslv_window` the PSLV-C25 launch-window schema;
- :mod:`.loading`     TOML, ``extends``, the schema of a ``study``, SHA-256, :func:`load_scenario`;
- :mod:`.messages`    pydantic errors as one-line "field: expected …" messages.

This module is the public surface the rest of the package uses.
"""

from __future__ import annotations

from .fields import ScenarioFile
from .loading import DEFAULT_SCENARIO_PATH, load_scenario, require_bound_names
from .pslv_coast import TRUTH_START, Scenario

__all__ = [
    "DEFAULT_SCENARIO_PATH",
    "TRUTH_START",
    "Scenario",
    "ScenarioFile",
    "load_scenario",
    "require_bound_names",
]
