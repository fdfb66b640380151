"""Hypothesis strategies for malformed inputs: world YAML (polygon and map_server + image),
config YAML, CARMEN logs, TUM and g2o files, and command lines.

Used by ``tests/test_fuzz.py`` and ``benchmarks/fuzz_counts.py`` (hypothesis is a dev
dependency; nothing else imports this package). Each strategy draws the *content* of a file
(text or bytes) or an argv list; :mod:`gnt_slam.testing.fuzz_targets` writes it and calls the
loader. The inputs mix plausible structure with garbage, so the loaders' validation is reached.
"""

from __future__ import annotations

import io
import math

import numpy as np
import yaml
from hypothesis import strategies as st
from PIL import Image

# --- shared pieces ------------------------------------------------------------------------

NUMBERS = st.one_of(
    st.integers(-10, 10), st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0, 0.0, -0.0, 1e-300, 1e300, 1e5, 1e6, -1, 0.05, math.pi]),
)
SCALARS = st.one_of(NUMBERS, st.booleans(), st.none(), st.text(max_size=8))
VALUES = st.recursive(SCALARS, lambda inner: st.one_of(
    st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=6), inner, max_size=3)),
    max_leaves=8)
GARBAGE_TEXT = st.text(max_size=200)
TOKENS = st.one_of(NUMBERS.map(repr), st.sampled_from(
    ["nan", "inf", "-inf", "NaN", "", "x", "1e999", "-0", "0x10", "1_0", "\x00", "9" * 30]))


def _yaml(doc) -> str:
    try:
        return yaml.safe_dump(doc, allow_unicode=True)
    except (yaml.YAMLError, ValueError):
        return "{}"


# --- worlds --------------------------------------------------------------------------------

@st.composite
def mutated(draw, base: dict, replacements: dict) -> dict:
    """A valid document with 0-2 of its fields replaced (from ``replacements`` or any value),
    dropped, or joined by an unknown key: most inputs get past the first check."""
    doc = dict(base)
    for _ in range(draw(st.integers(0, 2))):
        action = draw(st.sampled_from(["replace", "replace", "drop", "add"]))
        key = draw(st.sampled_from(sorted(replacements)))
        if action == "replace":
            doc[key] = draw(st.one_of(replacements[key], VALUES))
        elif action == "drop":
            doc.pop(key, None)
        else:
            doc[draw(st.text(min_size=1, max_size=5))] = draw(VALUES)
    return doc


@st.composite
def ring(draw) -> list:
    """A closed ring round a random box, with a point or two perturbed (any number)."""
    x0, y0 = draw(st.integers(-5, 5)), draw(st.integers(-5, 5))
    w, h = draw(st.integers(1, 30)), draw(st.integers(1, 30))
    pts = [[x0, y0], [x0 + w, y0], [x0 + w, y0 + h], [x0, y0 + h]]
    for _ in range(draw(st.integers(0, 2))):
        k, axis = draw(st.integers(0, 3)), draw(st.integers(0, 1))
        pts[k][axis] = draw(NUMBERS)
    if draw(st.integers(0, 4)) == 0:
        pts = pts[: draw(st.integers(0, 3))]
    return pts + pts[:1] if draw(st.integers(0, 9)) else pts  # sometimes left open


POLYGON_BASE = {"boundary": [[0, 0], [6, 0], [6, 5], [0, 5], [0, 0]],
                "obstacles": [[[2, 2], [3, 2], [3, 3], [2, 3], [2, 2]]],
                "start": [1.0, 1.0, 0.0], "name": "fuzz"}
POLYGON_DOC = mutated(POLYGON_BASE, {
    "boundary": ring(), "obstacles": st.lists(ring(), max_size=3),
    "start": st.lists(NUMBERS, min_size=3, max_size=3), "name": SCALARS,
    "description": SCALARS})
WORLD_YAML = st.one_of(POLYGON_DOC.map(_yaml), POLYGON_DOC.map(_yaml), VALUES.map(_yaml),
                       GARBAGE_TEXT)


@st.composite
def image_bytes(draw) -> bytes:
    """A small PGM or PNG (random pixels, mostly free), or garbage bytes."""
    kind = draw(st.sampled_from(["PNG", "PPM", "PNG", "PPM", "garbage", "empty"]))
    if kind == "garbage":
        return draw(st.binary(max_size=200))
    if kind == "empty":
        return b""
    h, w = draw(st.integers(1, 40)), draw(st.integers(1, 40))
    seed = draw(st.integers(0, 2**32 - 1))
    pixels = np.random.default_rng(seed).choice([0, 205, 254, 254, 254, 128], size=(h, w))
    buf = io.BytesIO()
    Image.fromarray(pixels.astype(np.uint8), mode="L").save(buf, format=kind)  # PPM: a PGM
    data = buf.getvalue()
    if draw(st.integers(0, 5)) == 0:  # truncated
        data = data[: draw(st.integers(0, len(data)))]
    return data


RASTER_BASE = {"image": "map.img", "resolution": 0.05, "origin": [0.0, 0.0, 0.0],
               "occupied_thresh": 0.65, "free_thresh": 0.196, "negate": 0}
RASTER_DOC = mutated(RASTER_BASE, {
    "image": st.one_of(st.sampled_from(["missing.pgm", "", ".", "/"]), SCALARS),
    "resolution": NUMBERS, "origin": st.lists(NUMBERS, max_size=4),
    "occupied_thresh": NUMBERS, "free_thresh": NUMBERS,
    "negate": st.one_of(st.sampled_from([0, 1, 2, 0.0]), SCALARS),
    "mode": st.sampled_from(["trinary", "scale", "raw", "bogus"]),
    "start": st.lists(NUMBERS, min_size=3, max_size=3)})
RASTER_WORLD = st.tuples(RASTER_DOC.map(_yaml), image_bytes())

# --- config --------------------------------------------------------------------------------

SECTIONS = ["sim", "slam", "gaps", "gnt", "planning", "explore", "frontier", "seed"]
FIELDS = ["laser", "max_range_m", "dt_s", "front_end", "voxel_size_m", "n_beams", "strategy",
          "mapping", "max_steps", "alpha1", "theta_d_rad", "chase", "fov_rad"]
CONFIG_DOC = st.dictionaries(
    st.sampled_from(SECTIONS), st.one_of(
        st.dictionaries(st.sampled_from(FIELDS), st.one_of(
            VALUES, st.dictionaries(st.sampled_from(FIELDS), VALUES, max_size=3)), max_size=3),
        VALUES), max_size=3)
CONFIG_YAML = st.one_of(CONFIG_DOC.map(_yaml), VALUES.map(_yaml), GARBAGE_TEXT)

# --- CARMEN logs ---------------------------------------------------------------------------


@st.composite
def carmen_line(draw) -> str:
    kind = draw(st.sampled_from(["FLASER", "ROBOTLASER1", "ODOM", "PARAM", "#", "SYNC", "junk"]))
    if kind == "FLASER":
        n = draw(st.integers(-2, 8))
        fields = draw(st.lists(TOKENS, min_size=0, max_size=max(n, 0) + 12))
        return " ".join(["FLASER", str(n), *fields])
    if kind == "ROBOTLASER1":
        return " ".join(["ROBOTLASER1", *draw(st.lists(TOKENS, max_size=30))])
    if kind == "ODOM":
        return " ".join(["ODOM", *draw(st.lists(TOKENS, max_size=10))])
    if kind == "PARAM":
        name = draw(st.sampled_from(["robot_front_laser_max", "robot_frontlaser_offset", "x"]))
        return " ".join(["PARAM", name, *draw(st.lists(TOKENS, max_size=2))])
    return draw(st.text(max_size=40)).replace("\n", " ")


VALID_FLASER = "FLASER 3 1.0 2.0 1.5 0 0 0 0 0 0 1.0 host 1.0"
CARMEN_TEXT = st.lists(st.one_of(carmen_line(), st.just(VALID_FLASER)), max_size=6).map(
    "\n".join)
CARMEN_LOG = st.one_of(CARMEN_TEXT.map(str.encode), st.binary(max_size=200))

# --- TUM and g2o ---------------------------------------------------------------------------

TUM_TEXT = st.one_of(
    st.lists(st.lists(TOKENS, max_size=9).map(" ".join), max_size=5).map("\n".join),
    GARBAGE_TEXT)
G2O_LINE = st.tuples(st.sampled_from(["VERTEX_SE2", "EDGE_SE2", "FIX", ""]),
                     st.lists(TOKENS, max_size=12)).map(lambda t: " ".join([t[0], *t[1]]))
G2O_FILE = st.one_of(st.lists(G2O_LINE, max_size=5).map("\n".join).map(str.encode),
                     st.binary(max_size=200))

# --- command lines -------------------------------------------------------------------------

# value-taking options per command with values that are never a working input: a run can
# never start (required inputs are missing or bad), so every argv must fail quickly
BAD_OPTION_VALUES = {
    "explore": {"--world": ["no_such_world", "missing.yaml", "", "generated:x"],
                "--strategy": ["random", ""], "--mapping": ["magic"], "--seed": ["abc", "1.5"],
                "--max-steps": ["-", "1e3"], "--config": ["missing.yaml"],
                "--max-path-m": ["far", "nan"]},
    "benchmark": {"--worlds": ["no_such_world", ",", "generated:"], "--seeds": ["4-2", "x"],
                  "--workers": ["0", "many"], "--strategies": ["random"],
                  "--max-steps": ["x"], "--connect-timeout": ["soon"]},
    "slam": {"--log": ["missing.clf", ""], "--max-scans": ["many", "-1.5"],
             "--config": ["missing.yaml"], "--relations": ["missing.rel"]},
    "worlds": {},
}
FLAGS = {"explore": ["--gif", "--return-home"], "benchmark": [], "slam": [], "worlds": []}


@st.composite
def bad_argv(draw) -> list[str]:
    """``[command, options...]`` with bad or unknown options, bad values or missing values."""
    if draw(st.integers(0, 9)) == 0:
        return [draw(st.text(min_size=1, max_size=10))]  # an unknown command (or garbage)
    command = draw(st.sampled_from(sorted(BAD_OPTION_VALUES)))
    options = BAD_OPTION_VALUES[command]
    items = []
    for _ in range(draw(st.integers(0, 3))):
        if options and draw(st.booleans()):
            name = draw(st.sampled_from(sorted(options)))
            junk = st.text(max_size=6).map(lambda t: "@" + t)  # never a world or a file
            items.append([name, draw(st.one_of(st.sampled_from(options[name]), junk))])
        elif FLAGS[command]:
            items.append([draw(st.sampled_from(FLAGS[command]))])
    if command == "worlds" or not items or draw(st.booleans()):
        extra = draw(st.sampled_from(["unknown", "positional", "dangling"]))
        if extra == "unknown":
            items.append(["--" + draw(st.text("abcdefghijklmnopqrstuvwxyz-", min_size=1,
                                              max_size=8))])
        elif extra == "positional" or not options:
            items.append([draw(st.text(min_size=1, max_size=6)).lstrip("-") or "x"])
        else:
            items.append([draw(st.sampled_from(sorted(options)))])  # no value: last
    tail = items.pop() if items and len(items[-1]) == 1 else None
    order = draw(st.permutations(list(range(len(items)))))
    argv = [command] + [tok for k in order for tok in items[k]]
    return argv + (tail or [])
