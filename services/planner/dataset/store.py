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
    buffer = io.BytesIO()
    with gzip.GzipFile(fileobj=buffer, mode="wb", mtime=0) as member:
        member.write((record.model_dump_json() + "\n").encode())
    with path.open("ab") as sink:
        sink.write(buffer.getvalue())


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
