"""The studies layer: many closed-loop runs of the library's pieces, through
any executor with a resumable journal: the robustness battery and its
perturbations, basins of attraction, gain sweeps and gain tuning."""

from .battery import BatteryResult, battery
from .criterion import Criterion
from .perturbations import EFFECTS, Perturbation
from .specs import ControllerSpec, SystemSpec
from .sweeps import SweepMap, basin, gain_sweep
from .tuning import Objective, TuneResult, load_gains, tune

__all__ = ["battery", "BatteryResult", "Criterion", "EFFECTS", "Perturbation", "SystemSpec", "ControllerSpec",
           "basin", "gain_sweep", "SweepMap", "tune", "Objective", "TuneResult", "load_gains"]
