"""Strong-motion acceleration records: the file formats they come in, checked on load, and their processing.

Readers (each returns a ``Record``: times in s from the record's first sample,
acceleration in m/s^2):

- ``knet``: K-NET / KiK-net ASCII (NIED).  A 17-line header of ``key value`` lines
  (``Sampling Freq(Hz)  100Hz``, ``Dir.  N-S``, ``Scale Factor  7845(gal)/8223790``, ...,
  ``Memo.``), then integer counts, 8 per line.  Acceleration = counts x the scale factor
  (gal), less the record's mean (NIED's instruction: the counts carry the digitiser's
  offset), x 0.01 m/s^2 per gal.  The component is the ``Dir.`` line's (N-S, E-W, U-D;
  KiK-net's channels 1-6 are N-S, E-W, U-D of the borehole and the surface sensor).
- ``at2``: PEER NGA ``.AT2``.  Four header lines, the third naming the unit
  (``... IN UNITS OF G``), the fourth ``NPTS=  3930, DT= .0100 SEC``; then the NPTS
  values, any number per line.  g = 9.80665 m/s^2; the component is not in the file.
- ``table``: whitespace columns, ``#`` comments: time (s) and one or several
  acceleration columns in the case's unit (``scale`` converts).

A malformed file raises ``RecordError`` naming the file and the line: a header line
that does not parse, a value that is not a number, a K-NET data line short of 8 values
before the last, an AT2 record with fewer or more values than NPTS, a table whose times
do not increase or whose values are not finite.

Processing, as options of the case: ``baseline`` ("mean": the mean removed; "linear":
the least-squares line removed, ``scipy.signal.detrend``) and ``band_pass`` = [f_low,
f_high] Hz (a 4th-order Butterworth run forward and backward, zero phase,
``scipy.signal.sosfiltfilt``), in that order.
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

G_STANDARD = 9.80665     # m/s^2 per g
GAL = 0.01               # m/s^2 per gal
FORMATS = ("auto", "table", "knet", "at2")
KNET_COMPONENTS = {"N-S": "NS", "E-W": "EW", "U-D": "UD", "1": "NS", "2": "EW", "3": "UD", "4": "NS", "5": "EW",
                   "6": "UD"}
KNET_KEYS = ("Origin Time", "Lat.", "Long.", "Depth. (km)", "Mag.", "Station Code", "Station Lat.",
             "Station Long.", "Station Height(m)", "Record Time", "Sampling Freq(Hz)", "Duration Time(s)", "Dir.",
             "Scale Factor", "Max. Acc. (gal)", "Last Correction", "Memo.")
FILTER_ORDER = 4


class RecordError(ValueError):
    """A record that cannot be read: ``str`` names the file and the line."""

    def __init__(self, path, line: int | None, message: str):
        where = f"{path}" if line is None else f"{path}, line {line}"
        super().__init__(f"{where}: {message}")


@dataclass
class Record:
    times: np.ndarray          # s, from the first sample
    acceleration: np.ndarray   # m/s^2: (n,) one component, (n, k) the columns of a table
    component: str | None      # "EW", "NS", "UD" when the file says
    source: str                # the format read

    @property
    def dt(self) -> float:
        return float(self.times[1] - self.times[0])


def detect_format(path) -> str:
    """"knet", "at2" or "table" from the file's first lines."""
    with open(path, errors="replace") as f:
        head = [f.readline() for _ in range(4)]
    if head[0].startswith("Origin Time"):
        return "knet"
    if re.search(r"NPTS\s*=", head[3], re.I) or "PEER" in head[0].upper():
        return "at2"
    return "table"


def _number(text: str, path, line: int, what: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise RecordError(path, line, f"{what}: {text!r} is not a number") from None


def read_knet(path) -> Record:
    lines = Path(path).read_text(errors="replace").splitlines()
    if len(lines) < len(KNET_KEYS) + 1:
        raise RecordError(path, len(lines), f"K-NET header has {len(KNET_KEYS)} lines and data follow; "
                                            f"the file ends after {len(lines)}")
    header = {}
    for k, key in enumerate(KNET_KEYS):
        if not lines[k].startswith(key):
            raise RecordError(path, k + 1, f"expected the K-NET header line {key!r}, got {lines[k][:40]!r}")
        header[key] = lines[k][len(key):].strip()
    m = re.fullmatch(r"([\d.]+)\s*Hz", header["Sampling Freq(Hz)"])
    if m is None or not float(m.group(1)) > 0:
        raise RecordError(path, 11, f"sampling frequency {header['Sampling Freq(Hz)']!r}: expected e.g. '100Hz'")
    rate = float(m.group(1))
    m = re.fullmatch(r"([\d.Ee+-]+)\s*\(gal\)\s*/\s*([\d.Ee+-]+)", header["Scale Factor"])
    if m is None or not float(m.group(2)) > 0:
        raise RecordError(path, 14, f"scale factor {header['Scale Factor']!r}: expected e.g. '7845(gal)/8223790'")
    factor = float(m.group(1)) / float(m.group(2))
    component = KNET_COMPONENTS.get(header["Dir."])
    if component is None:
        raise RecordError(path, 13, f"direction {header['Dir.']!r}: expected one of {', '.join(KNET_COMPONENTS)}")
    counts = []
    data = lines[len(KNET_KEYS):]
    last = max((k for k, text in enumerate(data) if text.strip()), default=-1)
    for k, text in enumerate(data[: last + 1]):
        number = len(KNET_KEYS) + k + 1
        fields = text.split()
        if len(fields) != 8 and k != last:
            raise RecordError(path, number, f"{len(fields)} values; K-NET data lines hold 8 (the record is "
                                            "truncated or damaged)")
        counts += [_number(v, path, number, "count") for v in fields]
    if len(counts) < 2:
        raise RecordError(path, len(lines), "fewer than 2 samples")
    gal = np.asarray(counts) * factor
    return Record(np.arange(len(gal)) / rate, (gal - gal.mean()) * GAL, component, "knet")


def read_at2(path) -> Record:
    lines = Path(path).read_text(errors="replace").splitlines()
    if len(lines) < 5:
        raise RecordError(path, len(lines), "a PEER .AT2 file has 4 header lines, then the values")
    if not re.search(r"UNITS\s+OF\s+G\b", lines[2], re.I):
        raise RecordError(path, 3, f"expected the unit line '... IN UNITS OF G', got {lines[2][:60]!r}")
    m = re.search(r"NPTS\s*=\s*(\d+)\s*,?\s*DT\s*=\s*([\d.Ee+-]+)", lines[3], re.I)
    if m is None or not float(m.group(2)) > 0:
        raise RecordError(path, 4, f"expected 'NPTS= n, DT= dt SEC', got {lines[3][:60]!r}")
    npts, dt = int(m.group(1)), float(m.group(2))
    values = []
    for k, text in enumerate(lines[4:]):
        values += [_number(v, path, k + 5, "acceleration") for v in text.replace(",", " ").split()]
    if len(values) != npts:
        raise RecordError(path, len(lines), f"NPTS = {npts} but the file holds {len(values)} values "
                                            f"({'truncated' if len(values) < npts else 'too many'})")
    if npts < 2:
        raise RecordError(path, 4, "fewer than 2 samples")
    return Record(np.arange(npts) * dt, np.asarray(values) * G_STANDARD, None, "at2")


def read_table(path, scale: float = 1.0) -> Record:
    """Time (s) and acceleration columns (x ``scale`` to m/s^2); the times must increase."""
    rows, numbers = [], []
    for k, text in enumerate(Path(path).read_text(errors="replace").splitlines()):
        text = text.split("#", 1)[0].strip()
        if not text:
            continue
        fields = [_number(v, path, k + 1, "value") for v in text.split()]
        if numbers and len(fields) != len(rows[0]):
            raise RecordError(path, k + 1, f"{len(fields)} columns; the first data line has {len(rows[0])}")
        rows.append(fields)
        numbers.append(k + 1)
    if len(rows) < 2 or len(rows[0]) < 2:
        raise RecordError(path, None, "expected a time column and acceleration columns, at least 2 rows")
    table = np.asarray(rows)
    bad = ~np.isfinite(table).all(axis=1) | np.r_[False, np.diff(table[:, 0]) <= 0]
    if np.any(bad):
        k = int(np.argmax(bad))
        raise RecordError(path, numbers[k], "times must increase and values be finite")
    return Record(table[:, 0] - table[0, 0], table[:, 1:] * scale, None, "table")


def read_record(path, fmt: str = "auto", scale: float = 1.0) -> Record:
    """The record of ``path`` in m/s^2 (``scale`` multiplies: a table's unit, or a factor on top)."""
    if not Path(path).is_file():
        raise RecordError(path, None, "no such file")
    fmt = detect_format(path) if fmt == "auto" else fmt
    if fmt == "table":
        return read_table(path, scale)
    record = read_knet(path) if fmt == "knet" else read_at2(path)
    record.acceleration = record.acceleration * scale
    return record


def process(record: Record, baseline: str = "none", band_pass=None) -> np.ndarray:
    """The record's acceleration with the baseline removed and band-pass filtered (m/s^2)."""
    from scipy import signal

    a = np.asarray(record.acceleration, float)
    if baseline != "none":
        a = signal.detrend(a, axis=0, type="constant" if baseline == "mean" else "linear")
    if band_pass is not None:
        steps = np.diff(record.times)
        if np.ptp(steps) > 1e-6 * steps.mean():
            raise ValueError("band_pass needs a uniformly sampled record")
        nyquist = 0.5 / steps.mean()
        low, high = band_pass
        if not 0 < low < high < nyquist:
            raise ValueError(f"band_pass = [{low:g}, {high:g}] Hz must satisfy 0 < f_low < f_high < the "
                             f"Nyquist frequency {nyquist:g} Hz")
        sos = signal.butter(FILTER_ORDER, [low, high], btype="bandpass", fs=2 * nyquist, output="sos")
        a = signal.sosfiltfilt(sos, a, axis=0)
    return a


def horizontal_axes(rotation_deg: float, dim: int) -> dict[str, np.ndarray]:
    """Unit vectors of the EW, NS and UD components in the model's axes: EW at ``rotation_deg``
    counterclockwise (seen from above) from x, NS 90 degrees further, UD the vertical (last)
    axis.  In 2D the model's x axis takes the horizontal components' projections."""
    c, s = np.cos(np.radians(rotation_deg)), np.sin(np.radians(rotation_deg))
    if dim == 3:
        return {"EW": np.array([c, s, 0.0]), "NS": np.array([-s, c, 0.0]), "UD": np.array([0.0, 0.0, 1.0])}
    return {"EW": np.array([c, 0.0]), "NS": np.array([-s, 0.0]), "UD": np.array([0.0, 1.0])}
