"""A study's adaptive runs: :func:`sim.adaptive_batch.simulate_adaptive_batch` (the
Slotine–Li law) and :func:`sim.adaptive_fntsm.simulate_adaptive_fntsm` on a chunk's draws,
and what they record about π̂.

The controller keeps the nominal model: π̂(0) = the base parameters of the nominal
parameters (``base_parameters(standard_parameters(p))``), the regressor is evaluated at
the nominal runtime parameters (the kinematics are known; only the inertial parameters
are adapted). The plant is the run's draw.

*Payload terms*: the base parameters that the payload changes, i.e. the components of
β(π(p)) that move when the payload's mass parameter grows by 1 kg (by more than
:data:`PAYLOAD_TOLERANCE` of 1 + their size). Their final estimates
(``pi_hat_<name>``) and the plant's values (``pi_true_<name>``) are a ranking study's
columns, named by the base regressor's column labels (``link3.my`` → ``link3_my``).
"""

from __future__ import annotations

import importlib
import re
import threading
import types
from pathlib import Path

import numpy as np

from codegen.gains import Gains
from codegen.paths import GENERATED
from sim.adaptive_batch import AdaptiveBatch, simulate_adaptive_batch
from sim.adaptive_fntsm import AdaptiveFNTSMBatch, simulate_adaptive_fntsm
from sim.sweep.study import Study
from sim.sweep.study_laws import ADAPTIVE, ADAPTIVE_FNTSM, REGRESSOR, law_gains

#: A payload term moves by more than this (relative to 1 + its size) per kg of payload: a
#: COM a millimetre off an axis moves an inertia by 1e-6 kg m² per kg, not a payload term.
PAYLOAD_TOLERANCE = 1e-4
_packages: dict[str, types.SimpleNamespace | types.ModuleType] = {}
_lock = threading.Lock()


def package_of(folder: str | Path):
    """The generated functions of ``folder`` (the shipped package's module, or the folder
    loaded by :func:`sim.loader.load_package`), once per process."""
    folder = Path(folder).resolve()
    key = str(folder)
    with _lock:
        if key not in _packages:
            if folder.parent == GENERATED.resolve():
                _packages[key] = importlib.import_module(f"generated.{folder.name}")
            else:
                from sim.loader import load_package

                namespace: dict = {}
                load_package(f"kanegen_sweep_{folder.name}", str(folder / "__init__.py"),
                             namespace)
                _packages[key] = types.SimpleNamespace(**namespace)
        return _packages[key]


def base_parameters(package, p: np.ndarray) -> np.ndarray:
    """β(π(p)): the base parameters of runtime parameters ``p`` ((P,) or (K, P))."""
    return package.base_parameters(package.standard_parameters(p=np.asarray(p, dtype=float)))


def column_labels(package) -> list[str]:
    """The base regressor's column names (``link3_my``), from its manifest doc."""
    doc = package.PACKAGE.manifest.function(REGRESSOR).outputs[0].doc
    width = package.PACKAGE.manifest.function(REGRESSOR).outputs[0].shape[-1]
    found = dict(re.findall(r"(\d+): ([A-Za-z0-9_.]+)", doc))
    return [found.get(str(i), f"b{i}").replace(".", "_") for i in range(width)]


def payload_columns(study: Study, package, names: list[str], nominal: np.ndarray
                    ) -> list[int]:
    """The payload terms' indices (module docstring); none without a payload."""
    if study.payload_parameter is None:
        return []
    heavier = np.array(nominal, dtype=float)
    heavier[names.index(study.payload_parameter)] += 1.0
    a, b = base_parameters(package, nominal), base_parameters(package, heavier)
    moved = np.abs(b - a) > PAYLOAD_TOLERANCE * (1.0 + np.abs(a))
    return [int(i) for i in np.flatnonzero(moved)]


def simulate_adaptive_group(study: Study, package, nominal: np.ndarray, reference, q0, qd0,
                            plants: np.ndarray, disturbance, torque_limit,
                            pi_every: int = 0) -> AdaptiveBatch:
    """The adaptive law of ``study`` on K plants ``plants`` (K, P) from (q0, qd0) (K, n)."""
    return simulate_adaptive_batch(
        package, law_gains(study.laws, ADAPTIVE), reference, q0, qd0,
        base_parameters(package, nominal), duration=study.duration, dt=study.dt,
        params=nominal, plant_params=plants, disturbance=disturbance,
        torque_limit=torque_limit, regressor=REGRESSOR, pi_every=pi_every)


def simulate_adaptive_fntsm_group(study: Study, package, nominal: np.ndarray, gains: Gains,
                                  reference, q0, qd0, plants: np.ndarray, disturbance,
                                  torque_limit, pi_every: int = 0) -> AdaptiveFNTSMBatch:
    """Adaptive FNTSM (FNTSM ``gains``, the study's estimation table) on K plants."""
    return simulate_adaptive_fntsm(
        package, gains, law_gains(study.laws, ADAPTIVE_FNTSM), reference, q0, qd0,
        base_parameters(package, nominal), duration=study.duration, dt=study.dt,
        params=nominal, plant_params=plants, disturbance=disturbance,
        torque_limit=torque_limit, pi_every=pi_every, threads=1)   # a chunk: one core
