"""``sequences:`` continuous recordings of whole scenarios, for tracking and the twin in time.

A sequence is one scenario recorded at ``rate_hz`` for ``duration_s`` after ``warmup_s`` of simulated
time, frame after frame (frame ids contiguous), while SUMO writes its own measurements of the same run
(floating-car data, queues, trip infos, lane-area detectors). Sequences are never trained on: they are
drawn from scenario indices no frame dataset can use (see :data:`FIRST_SEQUENCE_SCENARIO`).
"""

from __future__ import annotations

from dataclasses import dataclass

from roadside.config.check import check as _check
from roadside.config.data import MAX_SCENARIOS

#: Scenario index of the first sequence. A frame dataset draws scenario ``i`` from ``[seed, i]`` with
#: ``i < DatasetConfig.num_scenarios <= MAX_SCENARIOS``; sequence ``k`` is scenario
#: ``FIRST_SEQUENCE_SCENARIO + k``, so its random stream (demand, mix, signals, vTypes, SUMO seed)
#: differs from that of every scenario of every frame dataset of the same seed, whatever its size.
FIRST_SEQUENCE_SCENARIO = MAX_SCENARIOS


@dataclass(frozen=True)
class SequenceConfig:
    """How many sequences each split gets, how long they run and how often a frame is taken.

    ``warmup_s`` must be a whole number of frame periods, so that the frames fall on the grid of SUMO's
    periodic outputs. ``val_sequences`` come first, then ``test_sequences`` (there is no train split: sequences are for
    evaluation). Each records ``frames_per_sequence = round(duration_s * rate_hz)`` frames, one every
    ``1 / rate_hz`` s of simulated time: at SUMO's 0.05 s step, 10 Hz is every 2nd step
    (:meth:`every_steps`; the rate must divide the step rate). The defaults, 2 val + 4 test sequences
    of 60 s at 10 Hz, are sized for the ``cpu`` profile: 3,600 frames. Measured on the 2-core CPU machine
    (cpu profile, a training job beside it): one 30 s sequence (300 frames) took 39 s with one worker
    (about 5 s of start-up and SUMO warm-up, then 0.11 s a frame), two 15 s sequences 27 s with two
    workers; so the default set takes about 6 min with 2 workers (8 min with one) and 2.1 GB (0.59 MB a
    frame), plus about 13 MB of SUMO outputs per sequence (mostly E2 intervals, written from t = 0).
    """

    val_sequences: int = 2
    test_sequences: int = 4
    duration_s: float = 60.0
    rate_hz: float = 10.0
    warmup_s: float = 120.0

    def __post_init__(self) -> None:
        _check(0 <= self.val_sequences <= 1000, "val_sequences", f"must be in [0, 1000], got {self.val_sequences}")
        _check(0 <= self.test_sequences <= 1000, "test_sequences",
               f"must be in [0, 1000], got {self.test_sequences}")
        _check(self.val_sequences + self.test_sequences >= 1, "val_sequences/test_sequences",
               "need at least one sequence")
        _check(0 < self.duration_s <= 3600, "duration_s", f"must be in (0, 3600], got {self.duration_s}")
        _check(0 < self.rate_hz <= 100, "rate_hz", f"must be in (0, 100], got {self.rate_hz}")
        _check(0 <= self.warmup_s <= 3600, "warmup_s", f"must be in [0, 3600], got {self.warmup_s}")
        periods = self.warmup_s * self.rate_hz  # SUMO's queue and E2 intervals start at t = 0, one per frame period
        _check(abs(periods - round(periods)) < 1e-6, "warmup_s",
               f"must be a whole number of frame periods (1 / rate_hz = {1 / self.rate_hz:g} s), got {self.warmup_s}")
        _check(self.frames_per_sequence >= 1, "duration_s",
               f"{self.duration_s} s at {self.rate_hz} Hz is less than one frame")

    @property
    def num_sequences(self) -> int:
        return self.val_sequences + self.test_sequences

    @property
    def frames_per_sequence(self) -> int:
        return int(round(self.duration_s * self.rate_hz))

    def every_steps(self, step_length_s: float) -> int:
        """SUMO steps between two frames; ConfigError unless ``rate_hz`` divides the step rate.

        >>> SequenceConfig().every_steps(0.05)
        2
        """
        steps = 1.0 / (self.rate_hz * step_length_s)
        _check(round(steps) >= 1 and abs(steps - round(steps)) < 1e-6, "rate_hz",
               f"{self.rate_hz} Hz is not a whole number of SUMO steps of {step_length_s} s")
        return int(round(steps))

    def scenario_index(self, k: int) -> int:
        """Scenario index of sequence ``k`` (``0 .. num_sequences - 1``)."""
        return FIRST_SEQUENCE_SCENARIO + k

    def split_of(self, k: int) -> str:
        """``'val'`` for the first ``val_sequences`` sequences, ``'test'`` for the rest."""
        return "val" if k < self.val_sequences else "test"
