"""Adams 2D ``ROAD_TYPE = 'STOCHASTIC_UNEVEN'``: random left and right track profiles.

The Adams Tire help ("Adams Tire 2D Road Model") defines the type as "synthetically
generated irregular road profiles that match measured stochastic properties of
typical roads. The profiles for left and right track are independent, or may have a
certain correlation." Its parameter table was not available to us (see below), so the
keys and their meaning here are our reading, written down so a file stays unambiguous.

Parameters ([PARAMETERS] block, in the file's [UNITS])
------------------------------------------------------
INTENSITY : -, required unless ROAD_CLASS is given
    Unevenness intensity: the displacement PSD at the reference angular spatial
    frequency Omega0 = 1 rad/m, in units of 1e-6 m^3, i.e. ``Gd(Omega0) = INTENSITY
    * 1e-6 m^3``; with waviness 2 this is the intensity of the white slope
    ("velocity") noise that integrates to the profile. It is the ISO 8608 class scale
    in the angular convention: A 1, B 4, C 16, D 64, E 256, ... (class limits 2, 8,
    32, ...; the COSIN road documentation lists classes on this scale). In cycles/m
    (n0 = 0.1): ``Gd(n) = INTENSITY * 1e-6 * 2 pi * (2 pi n)^-WAVINESS``, so
    INTENSITY 64 is Gd(n0) = 1.02e-3 m^3, ISO class D. Dimensionless: not scaled by
    [UNITS].
ROAD_CLASS : string, optional (ours)
    ISO 8608 class 'A'..'H' instead of INTENSITY (its geometric-mean Gd(n0), see
    `tireroad.roads.rough`); giving both is an error.
CORRELATION_RELATION : -, default 0 (independent tracks)
    Correlation of the left and right profiles, 0..1: their harmonics correlate with
    this value at every wave length, so the magnitude-squared coherence of the two
    tracks is CORRELATION_RELATION^2 and 1 gives identical tracks.
START : length, default 0
    Where the uneven section begins (road x).
LENGTH : length, default 1000 m (ours)
    Length of the uneven section; the road is flat (z = 0) before START and after
    START + LENGTH. The first and last FADE_LENGTH (length, default 1 m or LENGTH/4 if
    shorter, ours) blend
    in and out with a raised cosine so the road has no step.
SAMPLE_INTERVAL : length, default 0.01 m (ours)
    Spacing of the generated profile points; heights are linear between them.
WAVINESS : -, default 2 (ISO 8608)
WAVE_LENGTH_MIN, WAVE_LENGTH_MAX : length, defaults 2 SAMPLE_INTERVAL and 1/0.011 m (ours)
    Band of the generated waves (90.9 m: the lowest ISO 8608 octave band, 0.011 cycles/m).
TRACK_WIDTH : length, default 1.6 m (as POLY_LINE)
    The left profile lies on yr = +TRACK_WIDTH/2, the right on -TRACK_WIDTH/2; linear
    in between, held beyond (as POLY_LINE).
SEED : integer, optional (ours)
    Seed of the random generator. Without it the seed is derived from the file's own
    values: the top 53 bits of the first 8 bytes (little-endian) of the SHA-256 of the
    profile parameters in SI, each written with 12 significant digits as
    ``NAME=value`` joined by ``;`` in name order (INTENSITY or ROAD_CLASS, CORRELATION_RELATION,
    START, LENGTH, FADE_LENGTH, SAMPLE_INTERVAL, WAVINESS, the wave-length band,
    TRACK_WIDTH). The same file, or the same road in other units, gives the same
    profile; OFFSET, ROTATION_ANGLE_XY_PLANE and MU do not change it.

Common keys OFFSET / ROTATION_ANGLE_XY_PLANE / MU work as for every 2D road. The
profiles come from `tireroad.roads.rough.track_profiles` (sum of harmonics, random
phase, one inverse FFT; numpy's PCG64 generator), so on one machine and numpy version
the same file gives the same heights bit for bit.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field

import numpy as np

from tireroad.formats import units as U
from tireroad.errors import RoadError
from tireroad.formats.propfile import Block
from tireroad.roads import rough
from tireroad.roads.rdf2d import PolyLine, Profile, ProfileValues, positive

DEFAULT_LENGTH = 1000.0       # m of uneven road when the file gives no LENGTH
DEFAULT_SAMPLE = 0.01         # m between profile points
DEFAULT_FADE = 1.0            # m of raised-cosine blend at each end
MICRO = 1e-6                  # INTENSITY unit, m^3


def intensity_psd(intensity: float, waviness: float = rough.WAVINESS):
    """Gd(n) in m^3 (n in cycles/m) of an INTENSITY (Gd at Omega0 = 1 rad/m, 1e-6 m^3)."""
    def psd(n):
        return intensity * MICRO * 2.0 * math.pi * (2.0 * math.pi * np.asarray(n, dtype=float)) ** -waviness
    return psd


def class_intensity(road_class: str, waviness: float = rough.WAVINESS) -> float:
    """INTENSITY of an ISO 8608 class: Gd(n0) converted to Omega0 = 1 rad/m, in 1e-6 m^3."""
    return rough.class_gd(road_class) * (2.0 * math.pi * rough.N0) ** waviness / (2.0 * math.pi) / MICRO


def derived_seed(values: dict) -> int:
    """A 53-bit seed from named values (numbers with 12 significant digits, strings as is).

    53 bits: a property file holds numbers as doubles, so the seed can be copied into SEED.
    """
    text = ";".join(f"{k}={v:.12g}" if isinstance(v, float) else f"{k}={v}"
                    for k, v in sorted(values.items()))
    return int.from_bytes(hashlib.sha256(text.encode("ascii")).digest()[:8], "little") >> 11


@dataclass
class StochasticUneven(Profile):
    """STOCHASTIC_UNEVEN: seeded random left/right profiles (see the module doc)."""

    intensity: float
    correlation: float = 0.0
    start: float = 0.0
    length: float = DEFAULT_LENGTH
    sample: float = DEFAULT_SAMPLE
    fade: float = DEFAULT_FADE
    waviness: float = rough.WAVINESS
    wave_min: float | None = None
    wave_max: float = 1.0 / rough.N_MIN
    track: float = rough.TRACK
    seed: int | None = None
    road_class: str | None = None
    name = "STOCHASTIC_UNEVEN"
    _poly: PolyLine = field(init=False, repr=False)

    def __post_init__(self):
        wave_min = 2.0 * self.sample if self.wave_min is None else self.wave_min
        if self.seed is None:
            self.seed = derived_seed(self.seed_values())
        left, right = rough.track_profiles(intensity_psd(self.intensity, self.waviness), self.length,
                                           self.sample, self.seed, self.correlation,
                                           (1.0 / self.wave_max, 1.0 / wave_min))
        x = self.sample * np.arange(len(left))
        ramp = np.ones_like(x)
        if self.fade > 0:
            f = np.minimum(np.minimum(x, x[-1] - x) / self.fade, 1.0)
            ramp = 0.5 - 0.5 * np.cos(math.pi * f)
        self.x, self.left, self.right = self.start + x, left * ramp, right * ramp
        self._poly = PolyLine(self.x, self.left, self.right, self.track, flat_outside=True)

    def seed_values(self) -> dict:
        """The values the derived seed is made of (SI)."""
        level = {"ROAD_CLASS": self.road_class} if self.road_class else {"INTENSITY": float(self.intensity)}
        return {**level, "CORRELATION_RELATION": float(self.correlation), "START": float(self.start),
                "LENGTH": float(self.length), "FADE_LENGTH": float(self.fade),
                "SAMPLE_INTERVAL": float(self.sample), "WAVINESS": float(self.waviness),
                "WAVE_LENGTH_MIN": float(2.0 * self.sample if self.wave_min is None else self.wave_min),
                "WAVE_LENGTH_MAX": float(self.wave_max), "TRACK_WIDTH": float(self.track)}

    def psd(self, n) -> np.ndarray:
        """The stated displacement PSD Gd(n), m^3, n in cycles/m (0 outside the band)."""
        n = np.asarray(n, dtype=float)
        wave_min = 2.0 * self.sample if self.wave_min is None else self.wave_min
        inside = (n >= 1.0 / self.wave_max) & (n <= 1.0 / wave_min)
        with np.errstate(divide="ignore"):
            return np.where(inside, intensity_psd(self.intensity, self.waviness)(np.where(inside, n, 1.0)), 0.0)

    def evaluate(self, xr, yr) -> ProfileValues:
        return self._poly.evaluate(xr, yr)        # flat outside the section (FADE_LENGTH 0)

    def kernel_params(self):
        return self._poly.kernel_params()

    @classmethod
    def read(cls, block: Block) -> "StochasticUneven":
        # Keys that look like an intensity or a correlation under another name would otherwise
        # be ignored silently (the Adams key table was not available to check against).
        for key in block.entries:
            for part, ours in (("CORREL", "CORRELATION_RELATION"), ("INTENS", "INTENSITY")):
                if part in key and key != ours:
                    raise block.error(f"unknown key {key}; expected {ours} (see tireroad.roads.stochastic "
                                      "for the keys this reader takes)", key)
        waviness = positive(block, "WAVINESS", None, rough.WAVINESS)
        road_class = None
        if "ROAD_CLASS" in block:
            if "INTENSITY" in block:
                raise block.error("both INTENSITY and ROAD_CLASS given; expected one of them", "ROAD_CLASS")
            road_class = block.string("ROAD_CLASS").strip().upper()
            if road_class not in rough.ISO8608_CLASSES:
                raise block.error(f"unknown ISO 8608 class {road_class!r}; expected A-H", "ROAD_CLASS")
            intensity = class_intensity(road_class, waviness)
        else:
            intensity = positive(block, "INTENSITY", None, allow_zero=True)
        correlation = block.number("CORRELATION_RELATION", None, 0.0)
        if not 0.0 <= correlation <= 1.0:
            raise block.error(f"value {correlation:g}; expected 0 (independent tracks) .. 1 "
                              "(identical tracks)", "CORRELATION_RELATION")
        sample = positive(block, "SAMPLE_INTERVAL", U.LENGTH, DEFAULT_SAMPLE)
        length = positive(block, "LENGTH", U.LENGTH, DEFAULT_LENGTH)
        if length / sample + 1 > rough.MAX_NODES:
            raise block.error(f"LENGTH {length:g} m at SAMPLE_INTERVAL {sample:g} m is "
                              f"{length / sample:.3g} points; expected at most {rough.MAX_NODES}", "LENGTH")
        if length < 2 * sample:
            raise block.error(f"LENGTH {length:g} m is shorter than two SAMPLE_INTERVALs; expected "
                              "a longer uneven section", "LENGTH")
        fade = positive(block, "FADE_LENGTH", U.LENGTH, min(DEFAULT_FADE, length / 4), allow_zero=True)
        if 2 * fade > length:
            raise block.error(f"two fades of {fade:g} m do not fit in LENGTH {length:g} m; expected "
                              "2 FADE_LENGTH <= LENGTH", "FADE_LENGTH")
        wave_min = positive(block, "WAVE_LENGTH_MIN", U.LENGTH, 2.0 * sample)
        wave_max = positive(block, "WAVE_LENGTH_MAX", U.LENGTH, 1.0 / rough.N_MIN)
        if wave_min < 2.0 * sample * (1 - 1e-9):
            raise block.error(f"shortest wave {wave_min:g} m is below two SAMPLE_INTERVALs "
                              f"({2 * sample:g} m); expected WAVE_LENGTH_MIN >= 2 SAMPLE_INTERVAL",
                              "WAVE_LENGTH_MIN")
        if wave_max <= wave_min:
            raise block.error(f"longest wave {wave_max:g} m is not longer than the shortest "
                              f"{wave_min:g} m; expected WAVE_LENGTH_MAX > WAVE_LENGTH_MIN", "WAVE_LENGTH_MAX")
        seed = None
        if "SEED" in block:
            seed_value = block.number("SEED", None)
            if seed_value < 0 or seed_value != int(seed_value) or seed_value >= 2 ** 53:
                raise block.error(f"value {seed_value:g}; expected a whole number 0 .. 2^53 - 1 "
                                  "(exact in a property file)", "SEED")
            seed = int(seed_value)
        track = positive(block, "TRACK_WIDTH", U.LENGTH, rough.TRACK)
        try:
            return cls(intensity, correlation, block.number("START", U.LENGTH, 0.0), length, sample,
                       fade, waviness, wave_min if "WAVE_LENGTH_MIN" in block else None, wave_max,
                       track, seed, road_class)
        except RoadError as exc:                     # e.g. an empty band: name the file
            raise block.error(exc.message) from None

    def parameters(self):
        return {"intensity_1e-6_m3": self.intensity, "road_class": self.road_class,
                "correlation_relation": self.correlation, "start_m": self.start,
                "length_m": self.length, "sample_interval_m": self.sample, "fade_length_m": self.fade,
                "waviness": self.waviness, "seed": self.seed, "track_width_m": self.track,
                "height_sd_m": [float(np.std(self.left)), float(np.std(self.right))]}



def rdf_text(length: float, road_class: str | None = None, intensity: float | None = None,
             correlation: float = 0.5, seed: int | None = None, start: float = 0.0,
             sample: float = DEFAULT_SAMPLE, comment: str = "") -> str:
    """A STOCHASTIC_UNEVEN ``.rdf`` (metres, degrees) a user can keep and Adams-like tools read."""
    level = f" ROAD_CLASS              = '{road_class.upper()}'\n" if road_class else \
        f" INTENSITY               = {intensity!r}\n"
    lines = ["$" + "-" * 80 + "ROAD"]
    lines += [f"$ {c}" for c in (comment or "Random road, Adams 2D ROAD_TYPE = 'stochastic_uneven'.").splitlines()]
    lines += ["$ Keys and their meaning: tireroad.roads.stochastic (ROAD_CLASS, LENGTH, SAMPLE_INTERVAL",
              "$ and SEED are tireroad's; INTENSITY is Gd(Omega0 = 1 rad/m) in 1e-6 m^3).",
              "[MDI_HEADER]", " FILE_TYPE     = 'rdf'", " FILE_VERSION  = 5.00", " FILE_FORMAT   = 'ASCII'",
              "[UNITS]", " LENGTH        = 'meter'", " FORCE         = 'newton'", " ANGLE         = 'degree'",
              " MASS          = 'kg'", " TIME          = 'sec'",
              "[MODEL]", " METHOD        = '2D'", " ROAD_TYPE     = 'stochastic_uneven'",
              "[PARAMETERS]", " OFFSET                  = 0.0", " ROTATION_ANGLE_XY_PLANE = 0.0",
              " MU                      = 1.0"]
    text = "\n".join(lines) + "\n" + level
    text += (f" CORRELATION_RELATION    = {correlation!r}\n START                   = {start!r}\n"
             f" LENGTH                  = {length!r}\n SAMPLE_INTERVAL         = {sample!r}\n")
    if seed is not None:
        text += f" SEED                    = {int(seed)}\n"
    return text
