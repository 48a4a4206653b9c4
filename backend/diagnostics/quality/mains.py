"""Mains interference: 50/60 Hz lines and harmonics found in the rest period, notched out."""

from __future__ import annotations

import dataclasses

import numpy as np
from numpy.typing import NDArray
from scipy.signal import filtfilt, iirnotch

from backend.diagnostics.quality.findings import Finding, plain
from backend.i18n import Msg
from models.recording import Recording

MAINS_HZ = (50.0, 60.0)
HARMONICS = (1, 2, 3)
# Mains frequency wanders by a few tenths of a hertz: the line is searched this far.
SEARCH_HALFWIDTH_HZ = 0.5
SEARCH_STEP_HZ = 0.2  # the zero-padded spectrum's bin: the notch is 1.7 Hz wide
# A line this many standard errors above the noise is interference, not chance (a
# clean recording passes with a probability of 1 - 4e-6 per line).
DETECTION_SIGMA = 5.0
# Notch quality: 50/30 = 1.7 Hz wide, so the 25 Hz fundamental keeps 99.9 % of its
# amplitude and all of its phase (zero-phase filtering).
NOTCH_Q = 30.0
MIN_REST_S = 0.3
CHANNELS = ("plate_force_N", "plate_acceleration_m_s2")
UNITS = {"plate_force_N": "N", "plate_acceleration_m_s2": "m/s^2"}


@dataclasses.dataclass(frozen=True)
class Line:
    """A detected interference line in one channel."""

    channel: str
    f_hz: float
    amplitude: float
    sigma: float


def find_lines(x: NDArray[np.float64], fs_hz: float, channel: str) -> list[Line]:
    """Interference lines in a still stretch of a channel (the plate at rest).

    Each mains frequency and harmonic is searched in +/- SEARCH_HALFWIDTH_HZ of a
    zero-padded spectrum; the noise's amplitude standard error is sigma sqrt(2 / n) for
    n samples of white noise of standard deviation sigma.
    """
    x = x - np.mean(x)
    n = x.size
    nfft = 1 << int(np.ceil(np.log2(max(n, fs_hz / SEARCH_STEP_HZ))))
    amp = 2.0 * np.abs(np.fft.rfft(x, nfft)) / n
    f = np.fft.rfftfreq(nfft, 1.0 / fs_hz)
    sigma_amp = float(np.std(x)) * np.sqrt(2.0 / n)
    lines = []
    for base in MAINS_HZ:
        for k in HARMONICS:
            window = np.nonzero(np.abs(f - k * base) <= SEARCH_HALFWIDTH_HZ)[0]
            if window.size == 0:
                continue
            i = int(window[np.argmax(amp[window])])
            if amp[i] > DETECTION_SIGMA * sigma_amp:
                lines.append(Line(channel, float(f[i]), float(amp[i]), sigma_amp))
    return lines


def remove_mains(rec: Recording, rest_end: int) -> tuple[Recording, Finding | None]:
    """Detect mains lines in the rest period and notch them (zero phase) out of the channels.

    Returns the recording the analysis goes on with and the finding (None: no rest period
    long enough to look for the lines).
    """
    rest = rest_end
    t = rec.time_s[:rest] - rec.time_s[0]
    if t.size < 2 or t[-1] < MIN_REST_S:
        return rec, None
    lines = [
        line
        for name in CHANNELS
        if name in rec.channels
        for line in find_lines(rec.channels[name][:rest], rec.sample_rate_hz, name)
    ]
    limit = Msg("{sigma:g} standard errors of the noise", sigma=DETECTION_SIGMA)
    if not lines:
        return rec, Finding.ok(
            "mains_interference",
            None,
            limit,
            Msg("no 50/60 Hz mains interference in the force or acceleration"),
        )
    fs = rec.sample_rate_hz
    channels = dict(rec.channels)
    for line in lines:
        b, a = iirnotch(line.f_hz, NOTCH_Q, fs)
        channels[line.channel] = filtfilt(b, a, channels[line.channel])
    worst = max(
        (ln for ln in lines if ln.channel == "plate_force_N"),
        default=lines[0],
        key=lambda ln: ln.amplitude,
    )
    said = [
        Msg(
            "{amplitude:.1f} {unit} at {f_hz:.1f} Hz (force)",
            amplitude=ln.amplitude,
            unit=UNITS[ln.channel],
            f_hz=ln.f_hz,
        )
        if ln.channel == "plate_force_N"
        else Msg(
            "{amplitude:.1f} {unit} at {f_hz:.1f} Hz (acceleration)",
            amplitude=ln.amplitude,
            unit=UNITS[ln.channel],
            f_hz=ln.f_hz,
        )
        for ln in lines
    ]
    return dataclasses.replace(rec, channels=channels), Finding.fail(
        "mains_interference_removed",
        plain(worst.amplitude, 1),
        limit,
        Msg(
            "mains interference removed with a zero-phase notch before the per-cycle fit: "
            "{said:,}; check the stand's earthing and cable shielding",
            said=said,
        ),
        "note",
    )
