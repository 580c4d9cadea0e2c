"""The flight journal of a running job (``job.journal``): a job killed mid-run resumes where it stopped.

Every fitness call of the optimiser (one batch: the points ``x`` (N, D) in search coordinates and the
pruning ``bound`` (N,) or none) is appended to ``journal.bin`` in the job directory with its answer (the
values, the exact mask) and the particle-steps it flew. When the job runs again (the same config hash and
the same code), the optimiser starts again from its seed and asks the same batches; a batch whose ``x`` and
``bound`` equal the journalled ones bit for bit gets the journalled answer instead of new flights. Every
optimiser here is deterministic given its seed and the values it is told, so the resumed run is the
uninterrupted run, bit for bit (positions, values, best point, every output file), and only the batches
after the kill are flown. The first batch that differs from the journal (it cannot, unless the code or the
libraries changed without changing the fingerprint) ends the replay: the journal is cut there and the job
flies from that batch on.

File: frames ``<u32 length> <payload> <u32 crc32(payload)>``; the first payload is a JSON header
(format, config hash, code fingerprint, N, D), every other one a batch (:func:`pack`). A torn or corrupted
tail (a kill during a write) ends the journal at the last whole frame. A journal of another config, code or
shape is discarded. The job removes the journal once its outputs are complete. Writes are flushed to the
operating system after every batch (they survive a killed process; not a power cut, which costs at most the
batches the OS had not written).
"""

from __future__ import annotations

import hashlib
import json
import os
import struct
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..optim.base import Evaluation

JOURNAL = "journal.bin"
FORMAT = 1
_FRAME = struct.Struct("<I")
_BATCH = struct.Struct("<IIIB")  # call index k, N, D, has bound
_STEPS = struct.Struct("<qq")  # particle-steps flown, of which by pruned flights
PACKAGE = Path(__file__).resolve().parent.parent


def code_fingerprint(package: Path = PACKAGE) -> str:
    """sha256 (16 hex digits) of the code a flight's answer can depend on: every source file of the package but
    ``report/`` (the flights, the optimisers, and the pipeline that turns a config into a scenario and a fitness)
    and the numerical toolchain (Python, numpy, numba, llvmlite versions, the CPU)."""
    from ..sim.jit_cache import toolchain

    h = hashlib.sha256(repr(toolchain()).encode())
    for p in sorted(package.rglob("*.py")):
        rel = p.relative_to(package)
        if rel.parts[0] != "report":
            h.update(str(rel).encode() + b"\0" + p.read_bytes() + b"\0")
    return h.hexdigest()[:16]


@dataclass(frozen=True)
class Batch:
    """One journalled fitness call."""

    k: int
    x: np.ndarray  # (N, D) float64
    bound: np.ndarray | None  # (N,) float64
    values: np.ndarray  # (N,) float64, as returned
    exact: np.ndarray  # (N,) bool
    steps: int
    pruned_steps: int

    def matches(self, k: int, x: np.ndarray, bound: np.ndarray | None) -> bool:
        """The same call: index, points and bound equal bit for bit."""
        if k != self.k or x.shape != self.x.shape or x.tobytes() != self.x.tobytes():
            return False
        if bound is None or self.bound is None:
            return bound is None and self.bound is None
        return bound.shape == self.bound.shape and bound.tobytes() == self.bound.tobytes()


def pack(b: Batch) -> bytes:
    n, d = b.x.shape
    parts = [_BATCH.pack(b.k, n, d, b.bound is not None), np.ascontiguousarray(b.x, "<f8").tobytes()]
    if b.bound is not None:
        parts.append(np.ascontiguousarray(b.bound, "<f8").tobytes())
    parts += [np.ascontiguousarray(b.values, "<f8").tobytes(), np.asarray(b.exact, dtype=np.uint8).tobytes(),
              _STEPS.pack(b.steps, b.pruned_steps)]
    return b"".join(parts)


def unpack(payload: bytes) -> Batch:
    k, n, d, has_bound = _BATCH.unpack_from(payload, 0)
    expected = _BATCH.size + 8 * n * d + (8 * n if has_bound else 0) + 8 * n + n + _STEPS.size
    if len(payload) != expected:
        raise ValueError(f"journal batch of {len(payload)} bytes, expected {expected}")
    o = _BATCH.size
    x = np.frombuffer(payload, "<f8", n * d, o).reshape(n, d).astype(np.float64)
    o += 8 * n * d
    bound = None
    if has_bound:
        bound = np.frombuffer(payload, "<f8", n, o).astype(np.float64)
        o += 8 * n
    values = np.frombuffer(payload, "<f8", n, o).astype(np.float64)
    o += 8 * n
    exact = np.frombuffer(payload, np.uint8, n, o).astype(bool)
    o += n
    steps, pruned = _STEPS.unpack_from(payload, o)
    return Batch(k, x, bound, values, exact, steps, pruned)


def frame(payload: bytes) -> bytes:
    return _FRAME.pack(len(payload)) + payload + _FRAME.pack(zlib.crc32(payload))


def read_frames(data: bytes) -> tuple[list[bytes], int]:
    """The whole frames at the start of ``data`` and the byte offset where they end (a torn or corrupted
    frame and everything after it is not read)."""
    out, o = [], 0
    while o + _FRAME.size <= len(data):
        (length,) = _FRAME.unpack_from(data, o)
        end = o + _FRAME.size + length + _FRAME.size
        if end > len(data):
            break
        payload = data[o + _FRAME.size:o + _FRAME.size + length]
        if _FRAME.unpack_from(data, end - _FRAME.size)[0] != zlib.crc32(payload):
            break
        out.append(payload)
        o = end
    return out, o


def header(config_hash: str | None, code: str, particles: int, dims: int) -> dict:
    return {"format": FORMAT, "config_hash": config_hash, "code": code, "particles": particles, "dims": dims}


def load(path: Path, expect: dict) -> tuple[list[Batch], list[int], str]:
    """The batches of the journal at ``path`` written under the header ``expect``; the byte offsets where
    each batch's frame starts, then where the last ends (len(batches) + 1 numbers); and what happened
    (``"none"``: no journal; ``"replay"``; or why it was discarded). Batches must run k = 0, 1, ...; the
    first that does not (or does not parse) ends the journal there."""
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        return [], [0], "none"
    frames, _ = read_frames(data)
    if not frames:
        return [], [0], "discarded: no whole header"
    try:
        head = json.loads(frames[0].decode())
    except (UnicodeDecodeError, ValueError):
        return [], [0], "discarded: unreadable header"
    if head != expect:
        diff = sorted(k for k in set(head) | set(expect) if head.get(k) != expect.get(k))
        return [], [0], f"discarded: written with another {', '.join(diff)}"
    batches, offsets = [], [_FRAME.size * 2 + len(frames[0])]
    for payload in frames[1:]:
        try:
            b = unpack(payload)
        except (ValueError, struct.error):
            break
        if b.k != len(batches) or b.x.shape != (expect["particles"], expect["dims"]):
            break
        batches.append(b)
        offsets.append(offsets[-1] + _FRAME.size * 2 + len(payload))
    return batches, offsets, "replay"


class JournalFitness:
    """``fitness`` (search coordinates) with the journal at ``path``: journalled batches are answered from it,
    the others flown and appended. ``counters`` is the object whose ``steps`` / ``pruned_steps`` count the
    particle-steps flown (the closed-loop fitness); a replayed batch adds its journalled counts to them.
    ``replayed`` counts the batches answered from the journal; ``status`` says what :func:`load` found."""

    def __init__(self, fitness, path: str | os.PathLike, head: dict, counters=None):
        self.fitness, self.path, self.counters = fitness, Path(path), counters
        self.accepts_bound = bool(getattr(fitness, "accepts_bound", False))
        self._batches, self._offsets, self.status = load(self.path, head)
        self.journalled = len(self._batches)  # batches found in the journal
        self.replayed = self.calls = 0
        if self.status == "replay":
            self._file = open(self.path, "r+b")  # noqa: SIM115 (closed by close())
            self._file.truncate(self._offsets[-1])  # a torn tail goes
            self._file.seek(self._offsets[-1])
        else:
            self._file = open(self.path, "wb")  # noqa: SIM115
            self._write(json.dumps(head, sort_keys=True).encode())

    def _write(self, payload: bytes) -> None:
        self._file.write(frame(payload))
        self._file.flush()

    def _count(self, name: str) -> int:
        return int(getattr(self.counters, name, 0)) if self.counters is not None else 0

    def __call__(self, x: np.ndarray, bound: np.ndarray | None = None):
        k = self.calls
        self.calls += 1
        x = np.asarray(x, dtype=np.float64)
        bound = None if bound is None else np.asarray(bound, dtype=np.float64)
        if k < len(self._batches):
            b = self._batches[k]
            if b.matches(k, x, bound):
                self.replayed += 1
                if self.counters is not None:
                    self.counters.steps += b.steps
                    self.counters.pruned_steps += b.pruned_steps
                return Evaluation(b.values.copy(), b.exact.copy())
            # the run left the journal: cut it at this batch and fly from now on
            self._batches = self._batches[:k]
            self._file.truncate(self._offsets[k])
            self._file.seek(self._offsets[k])
            self.status = f"replay cut at batch {k}: the run asked other points"
        s0, p0 = self._count("steps"), self._count("pruned_steps")
        out = self.fitness(x) if bound is None else self.fitness(x, bound=bound)
        if hasattr(out, "exact") and hasattr(out, "values"):
            values, exact = np.asarray(out.values, dtype=np.float64), np.asarray(out.exact, dtype=bool)
        else:
            values = np.asarray(out, dtype=np.float64)
            exact = np.ones(values.shape, dtype=bool)
        if values.shape == (x.shape[0],):  # a malformed answer is the Evaluator's to refuse, not journalled
            self._write(pack(Batch(k, x, bound, values, exact, self._count("steps") - s0,
                                   self._count("pruned_steps") - p0)))
        return out

    def close(self) -> None:
        if not self._file.closed:
            self._file.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
