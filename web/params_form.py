"""A scenario's parameters as GUI controls, generated from the API's JSON schema.

``GET /api/v1/scenarios`` serves each scenario's pydantic JSON schema (type, bounds,
default, description, choices); ``field_specs`` reads it into one ``FieldSpec``
per parameter, and ``ParameterForm`` lays them out on a Viser GUI: a slider for a
number with both bounds, a number field otherwise, a checkbox for a switch and a
dropdown for a choice. ``FieldSpec.check`` refuses what the API would refuse
(not finite, out of bounds, not a listed choice) with a sentence the page shows, so
that a NaN typed into a number field is a message, never a request.
"""

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, Literal

import viser

from groundstation.protocol.rest import ParameterValue

Kind = Literal["slider", "number", "checkbox", "dropdown"]

SLIDER_STEPS = 100
"""A slider's range is cut into this many steps (rounded to a 1-2-5 step)."""

WIDEST_SLIDER = 1000.0
"""A number range wider than this gets a number field: a slider over 1 to 2000 m
cannot set 7 m."""


@dataclass(frozen=True)
class FieldSpec:
    """One parameter of a scenario, as the form shows and checks it."""

    name: str
    label: str
    kind: Kind
    default: ParameterValue
    description: str = ""
    minimum: float | None = None
    maximum: float | None = None
    exclusive_minimum: bool = False
    exclusive_maximum: bool = False
    step: float | None = None
    options: tuple[str, ...] = ()

    def check(self, value: Any) -> ParameterValue:
        """``value`` as the API takes it.

        Raises:
            ValueError: not of the parameter's kind, not finite, out of bounds or
                not one of the choices; the message names the parameter.
        """
        if self.kind == "checkbox":
            if not isinstance(value, bool):
                raise ValueError(f"{self.label}: must be on or off")
            return value
        if self.kind == "dropdown":
            if value not in self.options:
                raise ValueError(f"{self.label}: one of {', '.join(self.options)}")
            return str(value)
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ValueError(f"{self.label}: must be a number")
        number = float(value)
        if not math.isfinite(number):
            raise ValueError(f"{self.label}: must be a finite number")
        if self.minimum is not None and (
            number < self.minimum or (self.exclusive_minimum and number == self.minimum)
        ):
            bound = "above" if self.exclusive_minimum else "at least"
            raise ValueError(f"{self.label}: must be {bound} {self.minimum:g}")
        if self.maximum is not None and (
            number > self.maximum or (self.exclusive_maximum and number == self.maximum)
        ):
            bound = "below" if self.exclusive_maximum else "at most"
            raise ValueError(f"{self.label}: must be {bound} {self.maximum:g}")
        return number


def nice_step(span: float, steps: int = SLIDER_STEPS) -> float:
    """A 1, 2 or 5 times a power of ten close to ``span / steps``."""
    if not math.isfinite(span) or span <= 0.0:
        return 1.0
    raw = span / steps
    power = 10.0 ** math.floor(math.log10(raw))
    for factor in (1.0, 2.0, 5.0, 10.0):
        if raw <= factor * power:
            return factor * power
    return 10.0 * power


def field_specs(schema: Mapping[str, Any]) -> list[FieldSpec]:
    """The parameters of a pydantic JSON schema, in the schema's order.

    A property of a type the form cannot show (an object, a list) is left out: the
    scenario's default applies to it.
    """
    specs: list[FieldSpec] = []
    properties = schema.get("properties", {})
    if not isinstance(properties, Mapping):
        return specs
    for name, prop in properties.items():
        if not isinstance(prop, Mapping):
            continue
        spec = _spec(str(name), prop)
        if spec is not None:
            specs.append(spec)
    return specs


UNIT_SUFFIXES: tuple[tuple[str, str], ...] = (
    ("_mps", "m/s"),
    ("_m", "m"),
    ("_deg", "°"),
    ("_s", "s"),
    ("_hz", "Hz"),
)
"""Name suffixes (the project's unit convention) and the unit a label shows."""


def field_label(name: str) -> str:
    """``vmax_mps`` -> ``vmax (m/s)``, ``c_hit`` -> ``c hit``."""
    for suffix, unit in UNIT_SUFFIXES:
        if name.endswith(suffix) and len(name) > len(suffix):
            return f"{name[: -len(suffix)].replace('_', ' ')} ({unit})"
    return name.replace("_", " ")


def _spec(name: str, prop: Mapping[str, Any]) -> FieldSpec | None:
    label = field_label(name)
    description = str(prop.get("description") or "")
    default = prop.get("default")
    if "enum" in prop:
        options = tuple(str(o) for o in prop["enum"])
        if not options:
            return None
        choice = str(default) if default in options else options[0]
        return FieldSpec(name, label, "dropdown", choice, description, options=options)
    kind = prop.get("type")
    if kind == "boolean":
        return FieldSpec(name, label, "checkbox", bool(default), description)
    if kind not in ("number", "integer"):
        return None
    minimum, exclusive_min = _bound(prop, "minimum", "exclusiveMinimum")
    maximum, exclusive_max = _bound(prop, "maximum", "exclusiveMaximum")
    initial = float(default) if isinstance(default, int | float) else (minimum or 0.0)
    slider = (
        minimum is not None
        and maximum is not None
        and maximum - minimum <= WIDEST_SLIDER
    )
    step = (
        nice_step(maximum - minimum)
        if minimum is not None and maximum is not None
        else None
    )
    if kind == "integer":
        step = max(1.0, round(step or 1.0))
    return FieldSpec(
        name,
        label,
        "slider" if slider else "number",
        initial,
        description,
        minimum=minimum,
        maximum=maximum,
        exclusive_minimum=exclusive_min,
        exclusive_maximum=exclusive_max,
        step=step,
    )


def _bound(
    prop: Mapping[str, Any], inclusive: str, exclusive: str
) -> tuple[float | None, bool]:
    if isinstance(prop.get(inclusive), int | float):
        return float(prop[inclusive]), False
    if isinstance(prop.get(exclusive), int | float):
        return float(prop[exclusive]), True
    return None, False


def _slider_range(spec: FieldSpec) -> tuple[float, float]:
    """The slider's ends: an exclusive bound moves in by one step."""
    assert spec.minimum is not None
    assert spec.maximum is not None
    step = spec.step or 1.0
    low = spec.minimum + (step if spec.exclusive_minimum else 0.0)
    high = spec.maximum - (step if spec.exclusive_maximum else 0.0)
    return low, max(low, high)


OnChange = Callable[[FieldSpec, ParameterValue], None]
OnError = Callable[[str], None]


class ParameterForm:
    """The controls of one scenario's parameters inside the current GUI container.

    Args:
        gui: the client's GUI API (one form per browser).
        specs: from ``field_specs``.
        on_change: called with a checked value when the operator changes one.
        on_error: called with the reason when a value is refused.
        disabled: start disabled (no login yet).
    """

    def __init__(
        self,
        gui: viser.GuiApi,
        specs: list[FieldSpec],
        on_change: OnChange,
        on_error: OnError,
        disabled: bool = False,
    ) -> None:
        self.specs = specs
        self._handles: dict[str, Any] = {}
        for spec in specs:
            handle = _add_control(gui, spec, disabled)
            self._handles[spec.name] = handle
            handle.on_update(_on_update(spec, handle, on_change, on_error))

    def values(self) -> dict[str, ParameterValue]:
        """Every parameter's current, checked value.

        Raises:
            ValueError: a control holds a value the API would refuse.
        """
        return {
            spec.name: spec.check(self._handles[spec.name].value) for spec in self.specs
        }

    def set_disabled(self, disabled: bool) -> None:
        for handle in self._handles.values():
            handle.disabled = disabled

    def set_values(self, values: Mapping[str, ParameterValue]) -> None:
        """Show ``values`` (a running mission's) without calling ``on_change``."""
        for spec in self.specs:
            if spec.name in values:
                handle = self._handles[spec.name]
                value = values[spec.name]
                if handle.value != value:
                    set_value(handle, value)

    def remove(self) -> None:
        for handle in self._handles.values():
            handle.remove()
        self._handles.clear()


def set_value(handle: Any, value: Any) -> None:
    """Assign a GUI input's value (Viser types the setter narrower than mypy reads
    the property)."""
    handle.value = value


def _add_control(gui: viser.GuiApi, spec: FieldSpec, disabled: bool) -> Any:
    hint = spec.description or None
    if spec.kind == "checkbox":
        return gui.add_checkbox(
            spec.label, bool(spec.default), disabled=disabled, hint=hint
        )
    if spec.kind == "dropdown":
        return gui.add_dropdown(
            spec.label,
            spec.options,
            initial_value=str(spec.default),
            disabled=disabled,
            hint=hint,
        )
    assert isinstance(spec.default, float)
    if spec.kind == "slider":
        low, high = _slider_range(spec)
        return gui.add_slider(
            spec.label,
            min=low,
            max=high,
            step=spec.step or 1.0,
            initial_value=min(max(spec.default, low), high),
            disabled=disabled,
            hint=hint,
        )
    return gui.add_number(
        spec.label,
        spec.default,
        min=spec.minimum,
        max=spec.maximum,
        step=spec.step,
        disabled=disabled,
        hint=hint,
    )


def _on_update(
    spec: FieldSpec, handle: Any, on_change: OnChange, on_error: OnError
) -> Callable[[Any], None]:
    def callback(event: Any) -> None:
        if getattr(event, "client", None) is None:
            return  # set by the server (a mission's values), not by the operator
        try:
            value = spec.check(handle.value)
        except ValueError as exc:
            on_error(str(exc))
            return
        on_change(spec, value)

    return callback
