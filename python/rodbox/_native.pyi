"""Type stubs of the compiled module ``rodbox._native`` (python/src/lib.rs).

Every function takes and returns JSON text; ``rodbox/__init__.py`` is the documented API. The
``bool`` of each returned pair is True when a Ctrl-C interrupted the run.
"""

from typing import Callable, List, Optional, Tuple

__version__: str

_Progress = Optional[Callable[[float, str], object]]

def run_scenario(
    spec_json: str,
    base_dir: Optional[str] = None,
    origin: Optional[str] = None,
    out: Optional[str] = None,
    progress: _Progress = None,
) -> Tuple[str, bool]: ...
def run_study(
    target: str,
    is_json: bool,
    out: str,
    threads: Optional[int] = None,
    quick: bool = False,
    progress: _Progress = None,
) -> Tuple[str, bool]: ...
def diagnose(
    scenario_json: str,
    base_dir: str,
    origin: str,
    recordings: List[str],
    out: str,
    packings: List[str] = ...,
    normal_stress_kpa: Optional[float] = None,
    columns: List[str] = ...,
    fit_stiffness: bool = False,
    config_json: Optional[str] = None,
    progress: _Progress = None,
) -> Tuple[str, bool]: ...
def diagnose_defaults(scenario: str) -> str: ...
def check_scenario(spec_json: str, base_dir: Optional[str] = None, origin: Optional[str] = None) -> str: ...
