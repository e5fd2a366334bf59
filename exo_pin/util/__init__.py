"""The plumbing every stage shares: reading files with bounds (:mod:`~exo_pin.util.reading`), writing
them whole (:mod:`~exo_pin.util.writing`), arguments (:mod:`~exo_pin.util.arguments`), time and memory
budgets (:mod:`~exo_pin.util.budget`), the shipped files (:mod:`~exo_pin.util.resources`), Markdown tables
(:mod:`~exo_pin.util.report`), provenance (:mod:`~exo_pin.util.provenance`) and numba's cache
(:mod:`~exo_pin.util.numba_cache`).
"""

from __future__ import annotations

from .faces import lazy_face

_NAMES = {
    "real": "arguments", "of_type": "arguments", "is_whole": "arguments", "available_memory": "budget",
    "check_memory": "budget", "cores": "budget", "exit_with_parent": "budget", "human_bytes": "budget",
    "MEMORY_FRACTION": "budget", "Terminated": "budget", "sigterm_raises": "budget", "process_alive": "budget",
    "numba_cache_dir": "numba_cache", "package_provenance": "provenance", "machine_info": "provenance",
    "file_kind": "reading", "regular_file": "reading", "read_bytes": "reading", "read_text": "reading",
    "read_json": "reading", "read_yaml": "reading", "yaml_loader": "reading", "shown": "reading", "MiB": "reading",
    "CONFIG_MAX_BYTES": "reading", "JSON_MAX_DEPTH": "reading", "YAML_MAX_ALIASED_NODES": "reading", "fmt": "report",
    "markdown_table": "report", "URDF_DIR": "resources", "TEMPLATE": "resources", "COEFFICIENT_SETS": "resources",
    "coefficient_file": "resources", "load_coefficients": "resources", "leg_table": "resources",
    "rom_limits": "resources", "JOINT_NAMES": "resources", "replacing": "writing", "write_text": "writing",
    "write_bytes": "writing", "write_json": "writing", "save_figure": "writing", "write_error": "writing",
    "FILE_SYSTEM_ERRNOS": "writing", "missing_folders": "writing", "remove_empty": "writing",
    "not_regular": "writing", "temporary_name": "writing", "sweep_stale": "writing", "staged": "writing",
    "incomplete": "writing", "INCOMPLETE": "writing",
}
"""The public names, by the module that defines them."""
_MODULES = ('arguments', 'budget', 'faces', 'numba_cache', 'provenance', 'reading', 'report', 'resources', 'writing')

__all__ = [*_NAMES, *_MODULES]
__getattr__, __dir__ = lazy_face(__name__, _NAMES, _MODULES, globals())
