"""The base of every scenario record: unknown keys, wrong types and NaN/inf are refused, and a
validated record is frozen (pydantic; `telepass.config.loading` words the refusals)."""

from pydantic import BaseModel, ConfigDict


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False, frozen=True)
