"""Exception hierarchy of the balance_control package."""


class BalanceControlError(Exception):
    """Base class of every error raised by balance_control."""


class ParameterError(BalanceControlError, ValueError):
    """A model, controller or assist parameter is out of its valid range."""


class StateError(BalanceControlError, ValueError):
    """A state passed to the model or controller is not finite or inconsistent."""


class ProfileError(BalanceControlError, ValueError):
    """A recovery profile (ch. 6.4) cannot be computed from the given state."""
