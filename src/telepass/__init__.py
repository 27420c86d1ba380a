"""telepass: passivity-based bilateral telemanipulation, in the frequency and time domains."""

from telepass.errors import ScenarioError
from telepass.loading import load_scenario
from telepass.result import Result
from telepass.scenario import Scenario
from telepass.simulate import simulate
from telepass.sweeps import sweep

__all__ = ["Result", "Scenario", "ScenarioError", "load_scenario", "simulate", "sweep"]
__version__ = "0.1.0"
