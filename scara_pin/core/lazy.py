"""Names and classes of the heavy floors (numba, Pinocchio, toppra), read when first
used: the command line's options and the run's declaration (:mod:`scara_pin.sim.options`)
name a registry or a class without loading its module at start."""

from __future__ import annotations

from collections.abc import Sequence
from importlib import import_module
from typing import Any


class LazyAttr:
    """``scara_pin.<module>.<name>``, imported on the first :meth:`get`."""

    def __init__(self, module: str, name: str) -> None:
        self.module, self.name = module, name
        self._value: Any = None
        self._done = False

    def get(self) -> Any:
        if not self._done:
            self._value = getattr(import_module(f"scara_pin.{self.module}"), self.name)
            self._done = True
        return self._value

    def __repr__(self) -> str:
        return f"LazyAttr('scara_pin.{self.module}.{self.name}')"


class LazyNames(Sequence):
    """A registry's names: ``first``, then ``scara_pin.<module>.<name>`` (its keys or
    items), then ``extra``, read when first used; a sequence in every other way."""

    def __init__(self, module: str, name: str, *, first: tuple = (),
                 extra: tuple = ()) -> None:
        self.attr, self.first, self.extra = LazyAttr(module, name), first, extra
        self._values: tuple | None = None

    def _get(self) -> tuple:
        if self._values is None:
            self._values = (*self.first, *self.attr.get(), *self.extra)
        return self._values

    def __getitem__(self, i):
        return self._get()[i]

    def __len__(self) -> int:
        return len(self._get())

    def __contains__(self, value) -> bool:
        return value in self._get()

    def __iter__(self):
        return iter(self._get())

    def __repr__(self) -> str:
        return f"LazyNames({self.attr!r})"
