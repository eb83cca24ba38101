"""The dataset on disk: gzip JSON lines, one ProblemRecord per line, each line its own gzip
member so that an interrupted run leaves every finished record readable."""

from __future__ import annotations

import gzip
import io
import zlib
from collections.abc import Iterator
from pathlib import Path

from shared.schemas.dataset import ProblemRecord

RECORDS = "problems.jsonl.gz"
SUMMARY = "summary.json"


def records_path(directory: Path) -> Path:
    return Path(directory) / RECORDS


def append(directory: Path, record: ProblemRecord) -> None:
    path = records_path(directory)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("ab") as sink:
        sink.write(_member(record))


def rewrite(directory: Path, records: list[ProblemRecord]) -> None:
    """Replace the file by `records` (written beside it, then moved over it)."""
    path = records_path(directory)
    tmp = path.with_suffix(".tmp")
    tmp.unlink(missing_ok=True)
    with tmp.open("wb") as sink:
        for record in records:
            sink.write(_member(record))
    tmp.replace(path)


def _member(record: ProblemRecord) -> bytes:
    buffer = io.BytesIO()
    with gzip.GzipFile(fileobj=buffer, mode="wb", mtime=0) as member:
        member.write((record.model_dump_json() + "\n").encode())
    return buffer.getvalue()


def read(directory: Path) -> Iterator[ProblemRecord]:
    """Every complete record; a member cut short by an interrupted run is skipped."""
    path = records_path(directory)
    if not path.exists():
        return
    data = path.read_bytes()
    while data:
        decompressor = zlib.decompressobj(zlib.MAX_WBITS | 16)
        try:
            text = decompressor.decompress(data)
        except zlib.error:
            return
        if not decompressor.eof:
            return  # the last member was cut short
        for line in text.decode().splitlines():
            if line.strip():
                yield ProblemRecord.model_validate_json(line)
        data = decompressor.unused_data
