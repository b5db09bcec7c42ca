"""A node's parameters as one table: name, default, range or choices, whether it applies at
runtime, and what it means. The node declares them from the table (descriptors with ranges,
read-only unless the node applies changes), `NODE --help` prints it, and docs/parameters.md is
generated from it (`python -m vs_bringup.parameter_docs`)."""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.node import Node
from rclpy.qos import QoSProfile

from .qos import PROFILES, profile


class StartupError(Exception):
    """A node cannot start (bad parameter, missing device); main() prints it and exits 2."""


def actuation_delay_parameter() -> Parameter:
    """`actuation_delay`, the same for the actuator and the controller (one plant: the one
    the actuator makes is the one the controller designs for); after `frame_rate`."""
    from .loop_timing import LATENCY_BUDGET, default_actuation_delay

    return Parameter(
        "actuation_delay",
        lambda v: default_actuation_delay(v.number("frame_rate")),
        "s from a command's stamp (its image's instant) to its taking effect at the actuator;"
        " the controller designs for it as a compute_delay",
        0.0,
        1.0,
        shown=f"max(1/frame_rate, {LATENCY_BUDGET * 1e3:g} ms)",
    )


class ParameterValues(dict[str, object]):
    """The declared values by name, with typed reads (TypeError for a value of another kind:
    a parameter read as what it was not declared as)."""

    def number(self, name: str) -> float:
        value = self[name]
        if not isinstance(value, int | float | str):
            raise TypeError(f"parameter '{name}' is not a number: {value!r}")
        return float(value)

    def integer(self, name: str) -> int:
        value = self[name]
        if not isinstance(value, int | float | str):
            raise TypeError(f"parameter '{name}' is not an integer: {value!r}")
        return int(value)

    def text(self, name: str) -> str:
        return str(self[name])

    def flag(self, name: str) -> bool:
        return bool(self[name])

    def sequence(self, name: str) -> list[Any]:
        """An array parameter's items (rclpy's arrays hold bool, int, float or str)."""
        value = self[name]
        if not isinstance(value, Iterable):
            raise TypeError(f"parameter '{name}' is not an array: {value!r}")
        return list(value)

    def qos(self, key: str) -> QoSProfile:
        """The QoSProfile the `qos.<key>` parameter names."""
        return profile(self.text(f"qos.{key}"))


Default = object | Callable[[ParameterValues], object]


@dataclass(frozen=True)
class Parameter:
    """One parameter. `default` may be a function of the parameters declared before it (then
    `shown` says it in words); `runtime` parameters are applied by the node's set-parameters
    callback, the others are read-only: no parameter is accepted and then ignored."""

    name: str
    default: Default
    description: str
    lo: float | None = None
    hi: float | None = None
    choices: tuple[str, ...] | None = None
    runtime: bool = False
    shown: str = ""

    def default_for(self, before: ParameterValues) -> object:
        """The default, given the values declared before this parameter."""
        return self.default(before) if callable(self.default) else self.default

    def descriptor(self, default: object) -> ParameterDescriptor:
        desc = ParameterDescriptor(description=self.description, read_only=not self.runtime)
        if self.choices:
            desc.additional_constraints = "one of: " + ", ".join(self.choices)
        if self.lo is not None and self.hi is not None and not isinstance(default, bool):
            if isinstance(default, int):
                desc.integer_range = [
                    IntegerRange(from_value=int(self.lo), to_value=int(self.hi), step=1)
                ]
            elif isinstance(default, float):
                desc.floating_point_range = [
                    FloatingPointRange(from_value=self.lo, to_value=self.hi, step=0.0)
                ]
        return desc

    def default_text(self) -> str:
        """The default as the docs show it."""
        if self.shown:
            return self.shown
        d = self.default
        if isinstance(d, float) and math.isinf(d):
            return ".inf" if d > 0 else "-.inf"
        return repr(d) if isinstance(d, str | list) else str(d)

    def range_text(self) -> str:
        if self.choices:
            return ", ".join(self.choices)
        if self.lo is not None and self.hi is not None:
            if isinstance(self.default, int) and not isinstance(self.default, bool):
                return f"{int(self.lo)} to {int(self.hi)}"
            return f"{self.lo:g} to {self.hi:g}"
        return ""


def qos_parameter(key: str, default: str) -> Parameter:
    """The `qos.<key>` parameter naming the QoS profile of one of the node's topics."""
    return Parameter(f"qos.{key}", default, f"QoS profile of the {key} topic", choices=PROFILES)


class ParameterSchema:
    """A node's parameters, in declaration order."""

    def __init__(self, *params: Parameter) -> None:
        self.params = params
        self.by_name = {p.name: p for p in params}

    def __add__(self, other: ParameterSchema) -> ParameterSchema:
        return ParameterSchema(*self.params, *other.params)

    @property
    def runtime(self) -> tuple[str, ...]:
        """The names the node applies at runtime."""
        return tuple(p.name for p in self.params if p.runtime)

    def declare(self, node: Node) -> ParameterValues:
        """Declare every parameter on `node`; their values (StartupError with one line when a
        value given at start is out of range or not one of the choices)."""
        values = ParameterValues()
        for p in self.params:
            default = p.default_for(values)
            try:
                value = node.declare_parameter(p.name, default, p.descriptor(default)).value
            except Exception as exc:  # rclpy raises several exception types here
                raise StartupError(f"parameter '{p.name}': {str(exc).splitlines()[0]}") from None
            if p.choices and value not in p.choices:
                raise StartupError(
                    f"parameter '{p.name}' must be one of {', '.join(p.choices)}, got '{value}'"
                )
            values[p.name] = value
        return values

    def table(self) -> list[str]:
        """Markdown rows: name, default, range, runtime or read-only, description."""
        rows = [
            "| parameter | default | range | set at runtime | meaning |",
            "|---|---|---|---|---|",
        ]
        for p in self.params:
            cells = (f"`{p.name}`", f"`{p.default_text()}`", p.range_text(), p.description)
            name, default, span, meaning = (c.replace("|", "\\|") for c in cells)
            rows.append(
                f"| {name} | {default} | {span} | {'yes' if p.runtime else 'no'} | {meaning} |"
            )
        return rows

    def help_text(self, exe: str, summary: str) -> str:
        """What `exe --help` prints."""
        lines = [
            f"usage: {exe} [--ros-args -p NAME:=VALUE ... -r __ns:=/NAMESPACE]",
            "",
            summary,
            "",
            "parameters (default; range or choices; * applied at runtime, else read-only):",
        ]
        width = max(len(p.name) for p in self.params)
        for p in self.params:
            extra = f"; {p.range_text()}" if p.range_text() else ""
            lines.append(
                f"  {p.name:<{width}} {'*' if p.runtime else ' '} {p.description}"
                f" ({p.default_text()}{extra})"
            )
        return "\n".join(lines)


def declare(
    node: Node,
    name: str,
    default: object,
    description: str,
    lo: float | None = None,
    hi: float | None = None,
    choices: Sequence[str] | None = None,
    read_only: bool = True,
) -> object:
    """Declare one parameter outside a schema (as ParameterSchema.declare does) and return
    its value."""
    p = Parameter(
        name, default, description, lo, hi, tuple(choices) if choices else None, not read_only
    )
    return ParameterSchema(p).declare(node)[name]


def declare_qos(node: Node, key: str, default: str) -> QoSProfile:
    """Declare the `qos.<key>` parameter outside a schema; the QoSProfile it names."""
    return profile(str(ParameterSchema(qos_parameter(key, default)).declare(node)[f"qos.{key}"]))


def warn_unknown_parameters(node: Node) -> list[str]:
    """Log, once at start-up, every parameter override this node did not declare."""
    overrides = getattr(node, "_parameter_overrides", {}) or {}
    unknown = sorted(k for k in overrides if not node.has_parameter(k))
    for name in unknown:
        node.get_logger().warn(
            f"unknown parameter '{name}' ignored (not a parameter of {node.get_name()})"
        )
    return unknown


def reject_choices(
    params: Sequence[object], allowed: dict[str, Sequence[str]]
) -> SetParametersResult:
    """Runtime check of choice parameters (ranges are checked by rclpy itself)."""
    for p in params:
        name, value = getattr(p, "name", ""), getattr(p, "value", None)
        if name in allowed and value not in allowed[name]:
            return SetParametersResult(
                successful=False, reason=f"{name} must be one of {', '.join(allowed[name])}"
            )
    return SetParametersResult(successful=True)
