"""Exception classes of rodbox.

The native module raises these by name (``rodbox._native`` imports this module when it fails), so
every error a user sees is one of them or a built-in ``OSError`` / ``KeyboardInterrupt``. Bad
input is an :class:`InputError`, a ``ValueError``: ``except ValueError`` catches it, and its
message is the library's, naming the field, the value and the allowed range.
"""

from __future__ import annotations

import builtins

__all__ = ["RodboxError", "InputError", "SimulationError"]


class RodboxError(Exception):
    """Base class of every rodbox error."""


class InputError(RodboxError, ValueError):
    """A scenario, study, recording or setting is invalid (names the field, value and range)."""


class SimulationError(RodboxError, RuntimeError):
    """The engine stopped (a rod left the domain, a non-finite state)."""


# the native module asks for errors by class name; I/O errors stay the built-in class
OSError = builtins.OSError
