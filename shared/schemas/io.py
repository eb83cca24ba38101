"""Reading schema files with errors that name the offending field in one line."""

from __future__ import annotations

import json
from pathlib import Path
from typing import TypeVar

from pydantic import BaseModel, ValidationError

M = TypeVar("M", bound=BaseModel)


class SchemaError(ValueError):
    """A file or payload that is not valid JSON for its schema; the message is one line."""


def describe(error: ValidationError) -> str:
    """`field.path: problem` for the first error, plus how many more there are."""
    first = error.errors()[0]
    where = ".".join(str(p) for p in first["loc"]) or "(root)"
    more = error.error_count() - 1
    return f"{where}: {first['msg']}" + (f" (and {more} more errors)" if more else "")


def parse(model: type[M], text: str, source: str = "input") -> M:
    try:
        data = json.loads(text)
    except json.JSONDecodeError as err:
        raise SchemaError(f"{source}: not valid JSON: {err.msg} at line {err.lineno}") from None
    try:
        return model.model_validate(data)
    except ValidationError as err:
        raise SchemaError(f"{source}: {describe(err)}") from None


def load(model: type[M], path: str | Path) -> M:
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as err:
        raise SchemaError(f"{path}: cannot read: {err.strerror}") from None
    return parse(model, text, str(path))


def dump(model: BaseModel, path: str | Path) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(model.model_dump_json(indent=1) + "\n")
