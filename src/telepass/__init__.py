"""telepass: passivity-based bilateral telemanipulation, in the frequency and time domains."""

from telepass._version import __version__
from telepass.errors import ScenarioError
from telepass.loading import load_scenario
from telepass.result import Result
from telepass.scenario import Scenario
from telepass.simulate import simulate
from telepass.sweeps import sweep

__all__ = ["Result", "Scenario", "ScenarioError", "__version__", "load_scenario", "simulate",
           "sweep"]
