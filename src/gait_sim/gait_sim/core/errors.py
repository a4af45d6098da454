"""Exception hierarchy of gait_sim (every error says what to fix)."""


class GaitSimError(Exception):
    """Base class of every gait_sim error."""


class ConfigError(GaitSimError):
    """A subject, floor, sensor or scenario parameter is missing or out of range."""


class SimulationError(GaitSimError):
    """The integration diverged (NaN state, runaway penetration)."""


class DataError(GaitSimError):
    """The reference walking data could not be read or fitted."""
