"""
What every configuration section is built on: :class:`Section` and :class:`ConfigError`.

Plug-in modules subclass :class:`Section` for their own section (with a ``Literal`` discriminator
field, see :mod:`thymio_adapt.config.registry`). May import pydantic only.
"""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict, model_validator


class ConfigError(ValueError):
    """A configuration that cannot be used; the message names the field and the allowed values."""


class Section(BaseModel):
    """
    A frozen configuration section: unknown keys are errors, defaults are validated too.

    Every field needs a default (the seed's value) and a ``description`` saying what it is and
    where its number comes from; both show up in ``thymio-adapt config`` and as ROS parameters.
    """

    model_config = ConfigDict(extra="forbid", frozen=True, validate_default=True)

    @model_validator(mode="before")
    @classmethod
    def _no_bool_numbers(cls, data: Any) -> Any:
        """``robots: true`` is a mistake, not 1: a boolean for a number field is refused."""
        if isinstance(data, dict):
            for name, info in cls.model_fields.items():
                if info.annotation in (int, float) and isinstance(data.get(name), bool):
                    raise ValueError(f"{name}: a number is needed, not the boolean {data[name]!r}")
        return data
