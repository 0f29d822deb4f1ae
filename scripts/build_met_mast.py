"""Derive the compact met-mast file shipped in ``sb3_wsis/data`` from brightwind's demo record.

The source is ``brightwind/demo_datasets/demo_data.csv`` inside the MIT-licensed ``brightwind``
2.7.0 wheel (``pip download --no-deps brightwind==2.7.0``). Only the hub-height columns are kept
and renamed; no value is cleaned here, so the shipped file is the raw record and every cleaning
rule runs, visibly, at load time (:mod:`sb3_wsis.data.cleaning`)::

    python scripts/build_met_mast.py brightwind-2.7.0-py3-none-any.whl sb3_wsis/data/met_mast.csv.gz

The gzip header carries no timestamp or file name, so the same input gives the same bytes.
"""

from __future__ import annotations

import argparse
import gzip
import hashlib
import io
import zipfile
from pathlib import Path

import pandas as pd

#: Path of the record inside the wheel.
WHEEL_MEMBER = "brightwind/demo_datasets/demo_data.csv"

#: Source column -> shipped column. Spd80mS is the redundant 80 m anemometer that the cleaning
#: uses to repair the primary one; Dir78mS is the only vane near hub height.
COLUMNS = {
    "Spd80mN": "speed",
    "Spd80mNStd": "speed_std",
    "Spd80mS": "speed_backup",
    "Dir78mS": "direction",
}

#: The logger writes at most three decimals; rounding to them only removes float noise.
DECIMALS = 3


def read_source(path: Path) -> tuple[bytes, str]:
    """Read the raw record from a wheel or from the extracted CSV.

    :param path: the brightwind wheel (``.whl``) or ``demo_data.csv`` itself
    :return: the CSV bytes and a description of where they came from
    """
    if path.suffix == ".whl":
        with zipfile.ZipFile(path) as wheel:
            return wheel.read(WHEEL_MEMBER), f"{path.name}!{WHEEL_MEMBER}"
    return path.read_bytes(), path.name


def derive(raw_csv: bytes) -> pd.DataFrame:
    """Keep, rename and round the hub-height columns, without cleaning anything.

    :param raw_csv: the bytes of ``demo_data.csv``
    :return: a frame with a ``timestamp`` column (period start) and the columns of :data:`COLUMNS`
    """
    # The file starts with a UTF-8 byte-order mark.
    frame = pd.read_csv(io.BytesIO(raw_csv), encoding="utf-8-sig", usecols=["Timestamp", *COLUMNS])
    timestamps = pd.to_datetime(frame["Timestamp"], format="%Y-%m-%d %H:%M:%S")
    out = pd.DataFrame({"timestamp": timestamps.dt.strftime("%Y-%m-%dT%H:%M")})
    for source, target in COLUMNS.items():
        out[target] = frame[source].astype(float).round(DECIMALS)
    return out


def write_reproducible_gzip(frame: pd.DataFrame, output: Path) -> bytes:
    """Write ``frame`` as a gzip CSV whose bytes depend on the data only.

    :param frame: the derived frame
    :param output: destination path (``.csv.gz``)
    :return: the compressed bytes that were written
    """
    text = frame.to_csv(index=False, lineterminator="\n").encode("ascii")
    buffer = io.BytesIO()
    # mtime=0 and an empty file name keep the header free of build-time information.
    with gzip.GzipFile(filename="", mode="wb", fileobj=buffer, compresslevel=9, mtime=0) as stream:
        stream.write(text)
    data = buffer.getvalue()
    output.write_bytes(data)
    return data


def main(argv: list[str] | None = None) -> None:
    """Command-line entry point.

    :param argv: arguments (default: ``sys.argv[1:]``)
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("source", type=Path, help="brightwind-2.7.0-py3-none-any.whl or demo_data.csv")
    parser.add_argument(
        "output",
        type=Path,
        nargs="?",
        default=Path(__file__).resolve().parents[1] / "sb3_wsis" / "data" / "met_mast.csv.gz",
        help="output .csv.gz (default: sb3_wsis/data/met_mast.csv.gz)",
    )
    args = parser.parse_args(argv)
    raw, origin = read_source(args.source)
    frame = derive(raw)
    data = write_reproducible_gzip(frame, args.output)
    if args.source.suffix == ".whl":
        print(f"sha256 {args.source.name}: {hashlib.sha256(args.source.read_bytes()).hexdigest()}")
    print(f"sha256 {origin}: {hashlib.sha256(raw).hexdigest()}")
    print(f"sha256 {args.output.name}: {hashlib.sha256(data).hexdigest()}")
    first, last = frame["timestamp"].iloc[0], frame["timestamp"].iloc[-1]
    print(f"{len(frame)} records {first} .. {last}, {len(data)} bytes")


if __name__ == "__main__":
    main()
