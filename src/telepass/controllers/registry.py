"""The controller types by name: one module per type under `telepass.controllers`, each
declaring its `TYPE` (`telepass.controllers.kind.ControllerType`: its gain matrix or
state-space form, its own keys and their validation, its site split and what the
frequency-domain checks need). The schema, the CLI help and the analysis take the names from
here. A new type is a new module and a line in `BUILT_IN` and `_built_in` (or `register`, as a
test does).

The names are listed here as well as in their modules (a test checks they agree), so that
`names()` imports none of the types: `telepass --help` lists them without loading pydantic
(the four-channel blocks are a pydantic model).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from telepass.controllers.kind import ControllerType

BUILT_IN = ("position-force", "position-position", "position-position-reflected",
            "four-channel", "gain-matrix", "state-space")
DEFAULT = "position-force"  # the paper's, eq. (2)
_loaded: dict[str, ControllerType] = {}  # the built-in types, once imported
_registered: dict[str, ControllerType] = {}  # types added by `register`


def _built_in() -> dict[str, ControllerType]:
    """The built-in types by name, imported on first use."""
    from telepass.controllers import (
        four_channel,
        gain_matrix,
        position_force,
        position_position,
        position_position_reflected,
        state_space,
    )

    modules = (position_force, position_position, position_position_reflected, four_channel,
               gain_matrix, state_space)
    return {module.TYPE.name: module.TYPE for module in modules}


def _types() -> dict[str, ControllerType]:
    if not _loaded:
        _loaded.update(_built_in())
    return {**_loaded, **_registered} if _registered else _loaded


def register(kind: ControllerType) -> ControllerType:
    """Add a controller type; its name must be new (`unregister` takes it back)."""
    if kind.name in BUILT_IN or kind.name in _registered:
        raise ValueError(f"controller type {kind.name!r} is already registered")
    _registered[kind.name] = kind
    return kind


def unregister(name: str) -> None:
    """Take back a type `register` added."""
    if name in BUILT_IN:
        raise ValueError(f"controller type {name!r} is built in")
    del _registered[name]


def names() -> tuple[str, ...]:
    """Every `controller.type`: the built-in ones first, in the order the schema lists them."""
    return BUILT_IN + tuple(_registered)


def get(name: str) -> ControllerType:
    """The type called `name` (the schema admits no other)."""
    return _types()[name]


def of(controller) -> ControllerType:
    """The type of a scenario's `[controller]`."""
    return get(controller.type)


def owner(key: str) -> ControllerType | None:
    """The type whose own key `key` is, or None for a key every type reads."""
    return next((kind for kind in _types().values() if key in kind.keys), None)
