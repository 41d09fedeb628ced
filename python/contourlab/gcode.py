"""The G-code front end: RS274/NGC as LinuxCNC reads it, validated, into a :class:`Program`.

Dialect (DESIGN.md section 6): G0 G1 G2 G3 (centre and radius forms, full circles, helices,
P turns), G4, G17 G18 G19, G20 G21, G90 G91, G90.1 G91.1, G93 G94, G80, F, modal motion on
lines without a G word, N line numbers, ``%`` delimiters, ``( )`` and ``;`` comments,
``(MSG,...)``, block delete ``/``, M0 M1 (program stop), M2 M30 (program end; the rest of
the file is not read). S, T, M3-M9, G40, G49, G54, G61, G61.1, G64, G97, G98 and G99 are
accepted with one warning per kind of word, since they do not change the path. Everything
else LinuxCNC knows (O-words, #parameters, [expressions], canned cycles, cutter
compensation, other work offsets, rotary axes, ...) is a :class:`GCodeError` naming the
feature.

The checks, their order and their tolerances are LinuxCNC's (``rs274ngc``): one word per
letter, one code per modal group, at most four M codes, the feed checks of G1/G2/G3 in G94
and G93, the arc checks of ``convert_arc``/``arc_data_ijk``/``arc_data_r``. So is the order of
execution within a line: feed mode, then F, then G4, plane, units, distance modes, motion,
then stops. One consequence worth knowing: ``G20 F10`` sets 10 mm/min, because F is executed
before the unit switch on the same line, exactly as LinuxCNC does; and G94 (even when already
active) clears the feed rate.

Deliberate leniencies: a program may end without M2/M30 or without its closing ``%``
(LinuxCNC refuses such a file; a simulator taking snippets should not); lines are not limited
to LinuxCNC's 256 characters; a UTF-8 byte-order mark is skipped.

Performance: the commonest CAM line (``[N..] [G0|G1] [X..] [Y..] [Z..] [F..]``, plain
numbers) is matched by one compiled regex and executed directly whenever nothing about it is
unusual; otherwise the line takes the general path, which redoes it from scratch. There,
lines of plain words (letters, digits, signs, points, blanks) are tokenised by one
``findall`` without any per-word object; anything else (comments, ``/``, ``%``, odd
characters, numbers that need LinuxCNC's sign rules) goes through the exact, column-tracking
lexer. Columns for semantic errors are recovered by re-lexing only the failing line. Blocks
accumulate in ``array`` buffers, one row of 7 doubles per block, and become numpy columns
once at the end.
"""

from __future__ import annotations

import math
import re
from array import array
from itertools import islice
from pathlib import Path

import numpy as np

from .errors import GCodeError
from .program import ARC_CCW, ARC_CW, DWELL, LINE, RAPID, STOP, Program

__all__ = ["parse_gcode", "parse_file", "GCodeError"]

MM_PER_INCH = 25.4
#: LinuxCNC's CENTER_ARC_RADIUS_TOLERANCE_{MM,INCH} (2·0.01·√2 mm, 2·0.001·√2 in): the
#: allowed start/end radius difference of a centre-format arc, in program units.
CENTER_ARC_TOLERANCE_MM = 2 * 0.01 * math.sqrt(2.0)
CENTER_ARC_TOLERANCE_INCH = 2 * 0.001 * math.sqrt(2.0)
#: LinuxCNC's SPIRAL_RELATIVE_TOLERANCE.
SPIRAL_RELATIVE_TOLERANCE = 0.001
#: LinuxCNC's RADIUS_TOLERANCE_INCH (and its mm equivalent): smallest arc radius, and the slack
#: of a radius-format arc that is slightly too small to reach its end.
RADIUS_TOLERANCE_MM = 0.00005 * MM_PER_INCH
#: Positions beyond this (mm) are almost certainly a typo or garbage; they would also break
#: the geometry's floating point.
MAX_COORDINATE_MM = 1e9

# --------------------------------------------------------------------------------------------
# Code tables (G codes as integers times ten, as rs274ngc does: G61.1 -> 611)

# Supported G codes and their modal group.
_G_SUPPORTED = {
    0: 1, 10: 1, 20: 1, 30: 1, 800: 1,
    40: 0,
    170: 2, 180: 2, 190: 2,
    200: 6, 210: 6,
    900: 3, 910: 3,
    901: 4, 911: 4,
    930: 5, 940: 5,
    # Accepted with a warning: they change nothing on the path.
    400: 7, 490: 8, 540: 12, 610: 13, 611: 13, 640: 13, 970: 14, 980: 10, 990: 10,
}
# G codes LinuxCNC knows that this simulator does not: modal group and the feature's name.
_G_UNSUPPORTED = {
    50: (1, "cubic spline"), 51: (1, "quadratic B-spline"), 52: (1, "NURBS curve"),
    53: (0, "NURBS curve end"),
    70: (15, "lathe diameter mode"), 80: (15, "lathe radius mode"),
    100: (0, "setting offsets and tool data"),
    171: (2, "UV plane selection"), 181: (2, "WU plane selection"), 191: (2, "VW plane selection"),
    280: (0, "return to reference point"), 281: (0, "storing the reference point"),
    300: (0, "return to reference point"), 301: (0, "storing the reference point"),
    330: (1, "spindle-synchronized motion"), 331: (1, "rigid tapping"),
    382: (1, "probing"), 383: (1, "probing"), 384: (1, "probing"), 385: (1, "probing"),
    410: (7, "cutter radius compensation"), 411: (7, "dynamic cutter radius compensation"),
    420: (7, "cutter radius compensation"), 421: (7, "dynamic cutter radius compensation"),
    430: (8, "tool length offset"), 431: (8, "dynamic tool length offset"),
    432: (8, "additional tool length offset"),
    520: (0, "local coordinate system offset"), 530: (0, "motion in machine coordinates"),
    550: (12, "work coordinate system other than G54"), 560: (12, "work coordinate system other than G54"),
    570: (12, "work coordinate system other than G54"), 580: (12, "work coordinate system other than G54"),
    590: (12, "work coordinate system other than G54"), 591: (12, "work coordinate system other than G54"),
    592: (12, "work coordinate system other than G54"), 593: (12, "work coordinate system other than G54"),
    700: (1, "lathe finishing cycle"), 710: (1, "lathe roughing cycle"), 711: (1, "lathe roughing cycle"),
    720: (1, "lathe roughing cycle"), 721: (1, "lathe roughing cycle"),
    730: (1, "canned cycle"), 740: (1, "canned cycle"), 760: (1, "lathe threading cycle"),
    810: (1, "canned cycle"), 820: (1, "canned cycle"), 830: (1, "canned cycle"), 840: (1, "canned cycle"),
    850: (1, "canned cycle"), 860: (1, "canned cycle"), 870: (1, "canned cycle"), 880: (1, "canned cycle"),
    890: (1, "canned cycle"),
    920: (0, "coordinate system offset"), 921: (0, "coordinate system offset"),
    922: (0, "coordinate system offset"), 923: (0, "coordinate system offset"),
    950: (5, "feed per revolution"), 960: (14, "constant surface speed"),
}
_G_WARN = {
    400: "cutter compensation off", 490: "tool length offset off",
    540: "work coordinate system 1, taken as zero offset", 610: "exact path mode",
    611: "exact stop mode", 640: "path blending", 970: "spindle RPM mode",
    980: "canned-cycle return mode", 990: "canned-cycle return mode",
}

# M codes: modal group; supported stops/ends; warned; unsupported features.
_M_SUPPORTED = {0: 4, 1: 4, 2: 4, 30: 4, 3: 7, 4: 7, 5: 7, 6: 6, 7: 8, 8: 8, 9: 8}
_M_WARN = {3: "spindle clockwise", 4: "spindle counter-clockwise", 5: "spindle stop",
           6: "tool change", 7: "mist coolant", 8: "flood coolant", 9: "coolant off"}
_M_UNSUPPORTED = {
    19: (7, "spindle orientation"), 48: (9, "override control"), 49: (9, "override control"),
    50: (9, "override control"), 51: (9, "override control"), 52: (9, "override control"),
    53: (9, "override control"), 60: (4, "pallet-change pause"), 61: (6, "setting the tool number"),
    62: (5, "digital output"), 63: (5, "digital output"), 64: (5, "digital output"),
    65: (5, "digital output"), 66: (5, "waiting on an input"), 67: (5, "analog output"),
    68: (5, "analog output"), 70: (7, "saving modal state"), 71: (7, "invalidating modal state"),
    72: (7, "restoring modal state"), 73: (7, "saving modal state"),
    98: (None, "Fanuc-style subroutine call"), 99: (None, "Fanuc-style subroutine return"),
}
_M_MAX_PER_LINE = 4  # rs274ngc MAX_EMS

_WORD_FEATURES = {
    "A": "rotary axis A (the path has X, Y, Z only)",
    "B": "rotary axis B (the path has X, Y, Z only)",
    "C": "rotary axis C (the path has X, Y, Z only)",
    "U": "axis U (the path has X, Y, Z only)",
    "V": "axis V (the path has X, Y, Z only)",
    "W": "axis W (the path has X, Y, Z only)",
    "D": "D word (cutter radius compensation)",
    "H": "H word (tool length offset)",
    "L": "L word (G10, canned cycles, cutter compensation)",
    "E": "E word (threading and analog I/O)",
}
_MSG_O_WORD = "O-words (subroutines, loops and conditionals) are not supported"
_MSG_N_WORD = "N word (line number) must be at the start of the line"
_MSG_PARAMETER = "#parameters are not supported"
_MSG_EXPRESSION = "[expressions] are not supported"
_MSG_FUNCTION = "expression functions like sin[...] are not supported"
_UNARY = ("abs", "acos", "asin", "atan", "cos", "exists", "exp", "fix", "fup", "ln", "round", "sin",
          "sqrt", "tan")

_PLANE_NAMES = {2: "XY", 1: "XZ", 0: "YZ"}
# In-plane axis pair (first, second) per plane normal, ordered so that first x second = normal
# (right-handed): this is why G18's pair is (Z, X) and its "counter-clockwise" is about +Y.
_PLANE_AXES = {2: (0, 1), 1: (2, 0), 0: (1, 2)}
_AXIS = "XYZ"
_OFFSET = "IJK"

# The plain-words line: every letter followed by a value made of signs, digits, points and
# inner blanks. The value must start and end with a non-blank so that a line has exactly one
# decomposition (no backtracking blow-up on a near-miss).
_VALUE = r"[-+.0-9]++(?:[ \t]++[-+.0-9]++)*+"
# \x01 stands for a removed comment: a separator between words, never inside one (LinuxCNC
# rejects "X(c)1"). Lines that contain \x01 themselves never take this path.
_PLAIN_LINE = re.compile(r"(?:[ \t\x01]*+[A-Za-z][ \t]*+" + _VALUE + r")*+[ \t\x01]*+")
_SIMPLE_COMMENT = re.compile(r"\([^()]*\)|;.*")
_PLAIN_WORD = re.compile(r"([A-Za-z])[ \t]*(" + _VALUE + r")")
# The commonest CAM line, in its usual word order: [N..] [G0|G1] [X..] [Y..] [Z..] [F..]. It is
# handled without tokenising when nothing about it is unusual. Possessive quantifiers: a line
# has at most one way to match, so no backtracking is ever worth trying. Values are only
# number-ish here; float() decides (and a failure sends the line to the general path).
_FAST_LINE = re.compile(
    r"[ \t]*+(?:[Nn][0-9]++[ \t]*+)?+(?:[Gg]0?([01])[ \t]*+)?+(?:[Xx][ \t]*+([-+.0-9]++)[ \t]*+)?+"
    r"(?:[Yy][ \t]*+([-+.0-9]++)[ \t]*+)?+(?:[Zz][ \t]*+([-+.0-9]++)[ \t]*+)?+(?:[Ff][ \t]*+([-+.0-9]++)[ \t]*+)?+"
    r"\r?+")
_LINE_NUMBER = re.compile(r"[0-9]+(?:\.[0-9]+)?")
_REAL = re.compile(r"[0-9]+\.?[0-9]*|\.[0-9]+")
_TRAILING_SPACE = " \t\r\n\v\f"  # C isspace, what LinuxCNC strips from a line's end


def _gname(code10: int) -> str:
    return f"G{code10 // 10}" if code10 % 10 == 0 else f"G{code10 // 10}.{code10 % 10}"


def _g_cache() -> dict:
    cache = {}
    for c in list(_G_SUPPORTED) + list(_G_UNSUPPORTED):
        whole, tenth = divmod(c, 10)
        forms = [f"{whole}", f"{whole:02d}"] if tenth == 0 else [f"{whole}.{tenth}", f"{whole:02d}.{tenth}"]
        if tenth == 0:
            forms += [f"{whole}.0", f"{whole:02d}.0"]
        for form in forms:
            cache[form] = c
    return cache


_G_CACHE = _g_cache()
_M_CACHE = {form: m for m in list(range(200)) for form in (f"{m}", f"{m:02d}")}


class _LineError(Exception):
    """A semantic error on the current line; ``keys`` say which word to point the column at."""

    def __init__(self, message: str, keys=(("FIRST",),)):
        super().__init__(message)
        self.message = message
        self.keys = keys


class _LexError(Exception):
    def __init__(self, message: str, column: int):
        super().__init__(message)
        self.message = message
        self.column = column


def _gcode10(vs: str) -> int:
    """A G word's value as code*10 (LinuxCNC ``read_g``); ValueError if ``vs`` is not clean."""
    v10 = 10.0 * float(vs)
    if not math.isfinite(v10):
        raise _LineError(f"G code out of range: G{vs}", (("GVAL", vs),))
    value = math.floor(v10)
    frac = v10 - value
    if frac > 0.999:
        value = math.ceil(v10)
    elif frac > 0.001:
        raise _LineError(f"G code out of range: G{vs} (a G code has at most one decimal, like G61.1)",
                         (("GVAL", vs),))
    value = int(value)
    if value > 999:
        raise _LineError(f"G code out of range: G{vs}", (("GVAL", vs),))
    if value < 0:
        raise _LineError(f"Negative G code used: G{vs}", (("GVAL", vs),))
    return value


def _integer(vs: str, what: str, keys) -> int:
    """LinuxCNC ``read_integer_value``: within 0.0001 of an integer."""
    v = float(vs)
    if not math.isfinite(v):
        raise _LineError(f"{what} value out of range: {vs}", keys)
    value = math.floor(v)
    if v - value > 0.9999:
        value = math.ceil(v)
    elif v - value > 0.0001:
        raise _LineError(f"Non-integer value for integer: {what} {vs}", keys)
    return int(value)


def _char_repr(c: str) -> str:
    return f"'{c}'" if c.isprintable() and not c.isspace() else f"U+{ord(c):04X}"


def _lex(s: str, block_delete: bool):
    """Exact LinuxCNC-style lexing of one line (``close_and_downcase`` + ``read_items``).

    Returns ``(kind, words, columns)``: kind ``"ok"``, ``"skip"`` (block-deleted line) or
    ``"percent"`` (a lone ``%``); words as ``(LETTER, clean_value)`` pairs whose values are
    plain Python float literals; 1-based columns of the letters. Raises ``_LexError``.
    """
    stream = []  # (char, column) of everything outside comments, blanks removed, downcased
    i, n = 0, len(s)
    while i < n:
        c = s[i]
        if c == ";":
            break
        if c == "(":
            close = s.find(")", i + 1)
            inner = s.find("(", i + 1, close if close >= 0 else n)
            if inner >= 0:
                raise _LexError("Nested comment found", inner + 1)
            if close < 0:
                raise _LexError("Unclosed comment found", i + 1)
            stream.append(("(", i + 1))
            i = close + 1
            continue
        if c == " " or c == "\t" or c == "\r":
            i += 1
            continue
        stream.append((c.lower() if "A" <= c <= "Z" else c, i + 1))
        i += 1
    words, cols = [], []
    if not stream:
        return "ok", words, cols
    if len(stream) == 1 and stream[0][0] == "%":
        return "percent", words, cols
    p, m = 0, len(stream)
    if stream[0][0] == "/":
        if block_delete:
            return "skip", words, cols
        p = 1
    if p < m and stream[p][0] == "n":
        start_col = stream[p][1]
        p += 1
        q = p
        while q < m and (stream[q][0].isascii() and stream[q][0].isdigit() or stream[q][0] == "."):
            q += 1
        text = "".join(ch for ch, _ in stream[p:q])
        if not _LINE_NUMBER.fullmatch(text):
            raise _LexError("Bad format for the line number: the N word needs an unsigned integer", start_col)
        p = q
    while p < m:
        c, col = stream[p]
        if c == "(":
            p += 1
            continue
        if "a" <= c <= "z":
            if c == "n":
                raise _LexError(_MSG_N_WORD, col)
            if c == "o":
                raise _LexError(_MSG_O_WORD, col)
            value, p = _lex_value(stream, p + 1, c.upper(), col)
            words.append((c.upper(), value))
            cols.append(col)
            continue
        if c == "#":
            raise _LexError(_MSG_PARAMETER, col)
        if c == "[":
            raise _LexError(_MSG_EXPRESSION, col)
        if c == "@" or c == "^":
            raise _LexError("polar coordinates (@ and ^ words) are not supported", col)
        if c == "$":
            raise _LexError("spindle selection ($ word) is not supported", col)
        if c == "%":
            raise _LexError("'%' (program delimiter) must be alone on its line", col)
        if c == "/":
            raise _LexError("Bad character '/' used (block delete '/' must start the line)", col)
        raise _LexError(f"Bad character {_char_repr(c)} used", col)
    return "ok", words, cols


def _lex_value(stream, p: int, letter: str, col: int):
    """One real value after a letter (LinuxCNC ``read_real_value`` for plain numbers)."""
    m = len(stream)
    negative = False
    # LinuxCNC reads a sign not followed by a digit or '.' as a unary operator on the rest:
    # any run of signs multiplies out ("--1" is 1).
    while p < m and stream[p][0] in "+-":
        if p + 1 < m and (stream[p + 1][0].isascii() and stream[p + 1][0].isdigit() or stream[p + 1][0] == "."):
            break
        if p + 1 >= m:
            break
        negative ^= stream[p][0] == "-"
        p += 1
    if p >= m:
        raise _LexError(f"{letter} word has no value", col)
    c = stream[p][0]
    if c == "[":
        raise _LexError(_MSG_EXPRESSION, stream[p][1])
    if c == "#":
        raise _LexError(_MSG_PARAMETER, stream[p][1])
    if "a" <= c <= "z":
        rest = "".join(ch for ch, _ in stream[p:p + 7])
        if any(rest.startswith(u) for u in _UNARY):
            raise _LexError(_MSG_FUNCTION, stream[p][1])
        raise _LexError(f"{letter} word has no value (found '{c}')", col)
    q = p
    if q < m and stream[q][0] in "+-":
        negative ^= stream[q][0] == "-"
        q += 1
    r = q
    while r < m and (stream[r][0].isascii() and stream[r][0].isdigit() or stream[r][0] == "."):
        r += 1
    text = "".join(ch for ch, _ in stream[q:r])
    if not _REAL.fullmatch(text):
        shown = "".join(ch for ch, _ in stream[p:r]) or stream[p][0]
        if text.count(".") > 1 and _REAL.match(text):
            raise _LexError(f"Bad number format (trailing characters) parsing '{shown}' after {letter}", col)
        raise _LexError(f"Bad number format parsing '{shown}' after {letter}", col)
    return ("-" if negative else "") + text, r


def _column(s: str, keys, block_delete: bool) -> int:
    """1-based column of the first word matching one of ``keys`` on line ``s`` (1 if none)."""
    try:
        kind, words, cols = _lex(s, block_delete)
    except _LexError as exc:
        return exc.column
    if not words:
        return 1
    for key in keys:
        kind = key[0]
        if kind == "FIRST":
            return cols[0]
        if kind == "AXIS":
            for (letter, _), col in zip(words, cols):
                if letter in "XYZABCUVW":
                    return col
            continue
        if kind == "NONFINITE":
            for (letter, v), col in zip(words, cols):
                if not math.isfinite(float(v)):
                    return col
            continue
        if kind == "GVAL":  # the G word whose value is not a valid G code
            for (letter, v), col in zip(words, cols):
                if letter == "G":
                    try:
                        _gcode10(v)
                    except _LineError:
                        return col
            continue
        want = key[2] if len(key) > 2 else 1
        seen = 0
        for (letter, v), col in zip(words, cols):
            if kind == "L":
                hit = letter == key[1]
            elif letter != kind:
                hit = False
            else:
                try:
                    hit = (_gcode10(v) if kind == "G" else _integer(v, "M", ())) == key[1]
                except (_LineError, ValueError):
                    hit = False
            if hit:
                seen += 1
                if seen == want:
                    return col
    return 1


def _fmt(v: float) -> str:
    return f"{v:.4f}"


# --------------------------------------------------------------------------------------------


def parse_gcode(text: str, filename: str | None = None, start=(0.0, 0.0, 0.0), *,
                block_delete: bool = True) -> Program:
    """Parse and validate an RS274/NGC program (LinuxCNC dialect) into a :class:`Program`.

    Parameters
    ----------
    text : str
        The program text; lines end with ``\\n`` (a trailing ``\\r`` is ignored).
    filename : str, optional
        Named in errors and kept on the program.
    start : sequence of 3 float
        Machine position before the first block, mm.
    block_delete : bool
        LinuxCNC's block-delete switch (on by default, as in LinuxCNC): lines starting with
        ``/`` are skipped. Off: the ``/`` is ignored and the line runs.

    Returns
    -------
    Program
        One row per block that moves or holds the machine: positions in mm (G20 converted),
        feeds in mm/s, G93 block times and G4 dwells in s.

    Raises
    ------
    GCodeError
        The first invalid or unsupported word: message, file, 1-based line and column.
    """
    try:
        sx, sy, sz = (float(v) for v in start)
    except (TypeError, ValueError):
        raise ValueError(f"start must be three numbers (mm), got {start!r}") from None
    if not (math.isfinite(sx) and math.isfinite(sy) and math.isfinite(sz)):
        raise ValueError(f"start must be finite, got {start!r}")
    if text.startswith("\ufeff"):
        text = text[1:]
    return _parse_lines(text.split("\n"), filename, (sx, sy, sz), block_delete)


def parse_file(path, start=(0.0, 0.0, 0.0), *, block_delete: bool = True) -> Program:
    """Read a G-code file (UTF-8) and parse it with :func:`parse_gcode`.

    Parameters
    ----------
    path : str or os.PathLike
        The program file.
    start : sequence of 3 float
        Machine position before the first block, mm.
    block_delete : bool
        Skip lines starting with ``/`` (LinuxCNC's default).

    Returns
    -------
    Program

    Raises
    ------
    GCodeError
        The file cannot be read or is not UTF-8 text (line 0), or the program is invalid.
    """
    name = str(path)
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise GCodeError(f"cannot read program: {exc.strerror or exc}", file=name, line=0, column=0) from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        bad_line = data.count(b"\n", 0, exc.start) + 1
        raise GCodeError(f"program is not UTF-8 text (byte 0x{data[exc.start]:02x} on line {bad_line})",
                         file=name, line=0, column=0) from None
    del data  # a million-line file: keep one copy of the text, not two
    return parse_gcode(text, filename=name, start=start, block_delete=block_delete)


def _parse_lines(lines, filename, start, block_delete) -> Program:
    # One function with local state: attribute lookups and calls per line are what costs.
    cx, cy, cz = start
    scale = 1.0  # program length unit in mm (G21)
    inch = False
    absolute = True  # G90
    ijk_absolute = False  # G91.1
    inverse_time = False  # G94
    feed_rate = 0.0  # mm/min, physical; zero means unset, as in rs274ngc
    motion_mode = 800  # G80: LinuxCNC starts with no motion mode
    normal = 2  # G17

    rec = array("d")  # per block: motion, end x y z, feed mm/s, line, normal axis
    arcs = array("d")  # per arc: block index, centre x y z, extra turns
    extras = array("d")  # per dwell / inverse-time block: block index, kind (0 dwell, 1 time), seconds
    nblk = 0
    warned: dict = {}
    warnings: list = []

    def warn(word, what, lineno):
        if word not in warned:
            warned[word] = lineno
            warnings.append(f"{word} does not affect the simulation ({what}; first on line {lineno})")

    fast_line = _FAST_LINE.fullmatch
    inf = math.inf
    plain_line = _PLAIN_LINE.fullmatch
    strip_comments = _SIMPLE_COMMENT.sub
    findall = _PLAIN_WORD.findall
    g_cache = _G_CACHE
    m_cache = _M_CACHE
    nan = math.nan

    # The opening '%' (optional): the first non-blank line.
    first = 0
    while first < len(lines) and not lines[first].strip(_TRAILING_SPACE):
        first += 1
    percent = False
    if first < len(lines) and lines[first].lstrip(_TRAILING_SPACE).startswith("%"):
        opening = lines[first].rstrip(_TRAILING_SPACE)
        rest = opening.lstrip(_TRAILING_SPACE)[1:].strip(" \t\r")
        if rest and not rest.startswith((";", "(")):
            col = len(opening) - len(opening.lstrip(_TRAILING_SPACE)) + 2
            raise GCodeError("text after the opening '%' on its line", filename, first + 1, col)
        if rest.startswith("("):
            try:
                _lex(rest, block_delete)
            except _LexError as exc:
                raise GCodeError(exc.message, filename, first + 1, exc.column + (len(opening) - len(rest))) from None
        percent = True
        first += 1

    lineno = first
    s = ""
    try:
        for lineno, s in enumerate(islice(lines, first, None), first + 1):
            fm = fast_line(s)
            if fm is not None and not inverse_time:
                # The optimistic path: anything that would need a check to fail, or a mode this
                # path does not model, falls through to the general path below, which redoes
                # the line from scratch (nothing has been changed yet).
                gs, xs, ys, zs, fs = fm.groups()
                try:
                    fr = feed_rate if fs is None else float(fs) * scale
                    nx = cx if xs is None else float(xs) * scale if absolute else cx + float(xs) * scale
                    ny = cy if ys is None else float(ys) * scale if absolute else cy + float(ys) * scale
                    nz = cz if zs is None else float(zs) * scale if absolute else cz + float(zs) * scale
                except ValueError:
                    fr = -1.0  # not a plain number: the general path reports or reads it
                if gs is not None:
                    mtb = 0 if gs == "0" else 10
                elif xs is None and ys is None and zs is None:
                    mtb = -1
                else:
                    mtb = motion_mode
                if (0.0 <= fr < inf and (mtb == 0 or (mtb == 10 and fr != 0.0) or mtb == -1)
                        and -inf < nx + ny + nz < inf):
                    feed_rate = fr
                    if mtb != -1:
                        motion_mode = mtb
                        if xs is not None or ys is not None or zs is not None:
                            cx, cy, cz = nx, ny, nz
                            if mtb == 0:
                                rec.extend((RAPID, cx, cy, cz, nan, lineno, normal))
                            else:
                                rec.extend((LINE, cx, cy, cz, fr / 60.0, lineno, normal))
                            nblk += 1
                    continue
            s = s.rstrip(_TRAILING_SPACE)
            if not s:
                continue
            plain = s
            if "(" in s or ";" in s:
                plain = strip_comments("\x01", s)
                if "(" in plain or ")" in plain:
                    plain = "\x00"  # nested, unclosed or stray: the lexer reports it
                elif plain.lstrip(" \t")[:1] == "\x01" and plain.lstrip(" \t\x01")[:1] in ("N", "n"):
                    plain = "\x00"  # an N after a comment is not at the line start: the lexer says so
            if "\x01" not in s and plain_line(plain) is not None:
                words = findall(plain)
                clean = False
            else:
                kind, words, _ = _lex(s, block_delete)
                if kind == "skip":
                    continue
                if kind == "percent":
                    if percent:
                        break
                    raise _LexError("'%' ends a program only if the file starts with a '%' line",
                                    s.index("%") + 1)
                clean = True
            if not words:
                continue

            # ---- phase A: collect the words (no state changes, may retry with the exact lexer)
            while True:
                try:
                    x = y = z = vi = vj = vk = vr = vf = vp = vq = vs_ = vt = None
                    gl = ml = bad_word = None
                    acc = 0.0
                    w0 = 0
                    if words[0][0] in "Nn":
                        if not clean and not _LINE_NUMBER.fullmatch(words[0][1].replace(" ", "").replace("\t", "")):
                            raise ValueError  # let the exact lexer report it
                        w0 = 1
                    for wi in range(w0, len(words)):
                        letter, vs = words[wi]
                        if letter in "Gg":
                            c = g_cache.get(vs)
                            if c is None:
                                c = _gcode10(vs)
                            if gl is None:
                                gl = [c]
                            else:
                                gl.append(c)
                        elif letter in "Xx":
                            if x is not None:
                                raise _LineError("Multiple X words on one line", (("L", "X", 2),))
                            x = float(vs)
                            acc += x * 0.0
                        elif letter in "Yy":
                            if y is not None:
                                raise _LineError("Multiple Y words on one line", (("L", "Y", 2),))
                            y = float(vs)
                            acc += y * 0.0
                        elif letter in "Zz":
                            if z is not None:
                                raise _LineError("Multiple Z words on one line", (("L", "Z", 2),))
                            z = float(vs)
                            acc += z * 0.0
                        elif letter in "Ff":
                            if vf is not None:
                                raise _LineError("Multiple F words on one line", (("L", "F", 2),))
                            vf = float(vs)
                            acc += vf * 0.0
                        elif letter in "Ii":
                            if vi is not None:
                                raise _LineError("Multiple I words on one line", (("L", "I", 2),))
                            vi = float(vs)
                            acc += vi * 0.0
                        elif letter in "Jj":
                            if vj is not None:
                                raise _LineError("Multiple J words on one line", (("L", "J", 2),))
                            vj = float(vs)
                            acc += vj * 0.0
                        elif letter in "Kk":
                            if vk is not None:
                                raise _LineError("Multiple K words on one line", (("L", "K", 2),))
                            vk = float(vs)
                            acc += vk * 0.0
                        elif letter in "Rr":
                            if vr is not None:
                                raise _LineError("Multiple R words on one line", (("L", "R", 2),))
                            vr = float(vs)
                            acc += vr * 0.0
                        elif letter in "Mm":
                            c = m_cache.get(vs)
                            if c is None:
                                c = _integer(vs, "M", (("L", "M", (len(ml) if ml else 0) + 1),))
                            if ml is None:
                                ml = [c]
                            else:
                                ml.append(c)
                        elif letter in "Pp":
                            if vp is not None:
                                raise _LineError("Multiple P words on one line", (("L", "P", 2),))
                            vp = float(vs)
                            acc += vp * 0.0
                        elif letter in "Ss":
                            if vs_ is not None:
                                raise _LineError("Multiple S words on one line", (("L", "S", 2),))
                            vs_ = float(vs)
                            acc += vs_ * 0.0
                        elif letter in "Tt":
                            if vt is not None:
                                raise _LineError("Multiple T words on one line", (("L", "T", 2),))
                            vt = _integer(vs, "T", (("L", "T", 1),))
                        elif letter in "Qq":
                            if vq is not None:
                                raise _LineError("Multiple Q words on one line", (("L", "Q", 2),))
                            vq = float(vs)
                            acc += vq * 0.0
                        else:
                            up = letter.upper()
                            if up == "N":
                                raise _LineError(_MSG_N_WORD, (("L", "N", 1),))
                            if up == "O":
                                raise _LineError(_MSG_O_WORD, (("L", "O", 1),))
                            if bad_word is None:
                                bad_word = up  # reported after the G codes, which name the feature better
                    break
                except ValueError:
                    if clean:
                        raise
                    kind, words, _ = _lex(s, block_delete)  # raises the exact error, if any
                    clean = True
            if acc != 0.0:
                raise _LineError("Number out of range (overflows to infinity)", (("NONFINITE",),))

            # ---- G and M codes into modal groups
            g_motion = g_mode0 = g_plane = g_units = g_dist = g_ijk = g_feed = g_control = None
            if gl is not None:
                if len(gl) == 1 and (gl[0] == 10 or gl[0] == 0 or gl[0] == 20 or gl[0] == 30):
                    g_motion = gl[0]
                else:
                    groups = {}
                    for c in gl:
                        group = _G_SUPPORTED.get(c)
                        if group is None:
                            unsupported = _G_UNSUPPORTED.get(c)
                            if unsupported is not None:
                                raise _LineError(f"{unsupported[1]} ({_gname(c)}) is not supported", (("G", c),))
                            raise _LineError(f"Unknown G code used: {_gname(c)}", (("G", c),))
                        prev = groups.get(group)
                        if prev is not None:
                            if group == 1 and c == 800:
                                continue  # rs274ngc: G80 beside another motion code is ignored
                            if not (group == 1 and prev == 800):
                                raise _LineError(
                                    f"Two G codes used from the same modal group: {_gname(prev)} and {_gname(c)}",
                                    (("G", c, 2 if prev == c else 1),))
                        groups[group] = c
                    g_motion = groups.get(1)
                    g_mode0 = groups.get(0)
                    g_plane = groups.get(2)
                    g_units = groups.get(6)
                    g_dist = groups.get(3)
                    g_ijk = groups.get(4)
                    g_feed = groups.get(5)
                    g_control = groups.get(13)
                    for group in (7, 8, 12, 13, 14, 10):
                        c = groups.get(group)
                        if c is not None:
                            warn(_gname(c), _G_WARN[c], lineno)
            if bad_word is not None:
                raise _LineError(f"{_WORD_FEATURES[bad_word]} is not supported", (("L", bad_word, 1),))
            m_stop = None
            if ml is not None:
                if len(ml) > _M_MAX_PER_LINE:
                    raise _LineError("Too many M codes on line (at most 4)", (("L", "M", _M_MAX_PER_LINE + 1),))
                mgroups = {}
                for c in ml:
                    group = _M_SUPPORTED.get(c)
                    if group is None:
                        if c < 0:
                            raise _LineError(f"Negative M code used: M{c}", (("M", c),))
                        if c > 199:
                            raise _LineError(f"M code greater than 199: M{c}", (("M", c),))
                        if 100 <= c <= 199:
                            raise _LineError(f"user-defined M code M{c} is not supported", (("M", c),))
                        unsupported = _M_UNSUPPORTED.get(c)
                        if unsupported is not None:
                            raise _LineError(f"{unsupported[1]} (M{c}) is not supported", (("M", c),))
                        raise _LineError(f"Unknown M code used: M{c}", (("M", c),))
                    if group in mgroups:
                        raise _LineError(
                            f"Two M codes used from the same modal group: M{mgroups[group]} and M{c}",
                            (("M", c, 2 if mgroups[group] == c else 1),))
                    mgroups[group] = c
                m_stop = mgroups.get(4)
                for group in (6, 7, 8):
                    c = mgroups.get(group)
                    if c is not None:
                        warn(f"M{c}", _M_WARN[c], lineno)

            # ---- which motion the axis words belong to (rs274ngc enhance_block)
            axis_flag = x is not None or y is not None or z is not None
            ijk_flag = vi is not None or vj is not None or vk is not None
            if g_motion is not None:
                if g_motion == 800 and axis_flag:
                    raise _LineError("Cannot use axis values with G80", (("AXIS",),))
                mtb = g_motion
            elif axis_flag:
                if motion_mode == 800:
                    raise _LineError("Cannot use axis values without a G code that uses them "
                                     "(no motion mode is active: program G0, G1, G2 or G3)", (("AXIS",),))
                mtb = motion_mode
            elif ijk_flag and (motion_mode == 20 or motion_mode == 30):
                mtb = motion_mode
            else:
                mtb = -1
            is_arc = mtb == 20 or mtb == 30
            motion_keys = (("G", mtb), ("AXIS",), ("FIRST",))

            # ---- words that need a code to use them (rs274ngc check_items)
            if g_mode0 == 40:
                if vp is None:
                    raise _LineError("Dwell time missing with G4 (P word, seconds)", (("G", 40),))
                if g_motion == 20 or g_motion == 30:
                    raise _LineError("G4 not allowed with G2 or G3 because they both use P", (("G", 40),))
            if ijk_flag and not is_arc:
                letter = "I" if vi is not None else "J" if vj is not None else "K"
                raise _LineError(f"{letter} word with no G2 or G3 to use it", (("L", letter, 1),))
            if vr is not None and not is_arc:
                raise _LineError("R word with no G2 or G3 to use it", (("L", "R", 1),))
            turns = 0
            if vp is not None:
                if vp < 0.0:
                    raise _LineError("Negative P word used", (("L", "P", 1),))
                if not (g_mode0 == 40 or g_control == 640 or is_arc):
                    raise _LineError("P word with no G2, G3, G4 or G64 to use it", (("L", "P", 1),))
                if is_arc:
                    p_int = math.floor(vp + 0.5)
                    if abs(p_int - vp) > 0.001:
                        raise _LineError("P value not an integer with G2 or G3", (("L", "P", 1),))
                    if p_int < 1:
                        raise _LineError("P value should be 1 or greater with G2 or G3", (("L", "P", 1),))
                    if p_int > 1_000_000:
                        raise _LineError("P value (number of turns) out of range with G2 or G3", (("L", "P", 1),))
                    turns = int(p_int) - 1
            if vq is not None and g_control != 640:
                raise _LineError("Q word with no G64 to use it", (("L", "Q", 1),))
            if vf is not None and vf < 0.0:
                raise _LineError("Negative F word used", (("L", "F", 1),))
            if vs_ is not None:
                if vs_ < 0.0:
                    raise _LineError("Negative spindle speed used", (("L", "S", 1),))
                warn("S", "spindle speed", lineno)
            if vt is not None:
                if vt < 0:
                    raise _LineError("Negative tool id used", (("L", "T", 1),))
                warn("T", "tool selection", lineno)

            # ---- execute, in rs274ngc's order: feed mode, F, dwell, plane, units, modes, motion
            if g_feed is not None:
                inverse_time = g_feed == 930
                if not inverse_time:
                    feed_rate = 0.0  # rs274ngc convert_feed_mode: G94 clears the feed rate
            if vf is not None and not inverse_time:
                feed_rate = vf * scale
            if g_mode0 == 40:
                rec.extend((DWELL, cx, cy, cz, nan, lineno, normal))
                extras.extend((nblk, 0.0, vp))
                nblk += 1
            if g_plane is not None:
                normal = 2 if g_plane == 170 else 1 if g_plane == 180 else 0
            if g_units is not None:
                inch = g_units == 200
                scale = MM_PER_INCH if inch else 1.0
            if g_dist is not None:
                absolute = g_dist == 900
            if g_ijk is not None:
                ijk_absolute = g_ijk == 901

            if mtb == 10 or mtb == 0:
                if mtb == 10:
                    if inverse_time:
                        if vf is None:
                            raise _LineError("F word missing with inverse time G1 move", motion_keys)
                        if vf == 0.0:
                            raise _LineError("Zero F word with inverse time G1 move", (("L", "F", 1),))
                    elif feed_rate == 0.0:
                        raise _LineError("Cannot do G1 with zero feed rate (no F word since the start "
                                         "or since the last G94)", motion_keys)
                motion_mode = mtb
                if axis_flag:
                    if absolute:
                        if x is not None:
                            cx = x * scale
                        if y is not None:
                            cy = y * scale
                        if z is not None:
                            cz = z * scale
                    else:
                        if x is not None:
                            cx += x * scale
                        if y is not None:
                            cy += y * scale
                        if z is not None:
                            cz += z * scale
                    if mtb == 0:
                        rec.extend((RAPID, cx, cy, cz, nan, lineno, normal))
                    elif inverse_time:
                        rec.extend((LINE, cx, cy, cz, nan, lineno, normal))
                        extras.extend((nblk, 1.0, 60.0 / vf))
                    else:
                        rec.extend((LINE, cx, cy, cz, feed_rate / 60.0, lineno, normal))
                    nblk += 1
            elif is_arc:
                if vr is None and not ijk_flag:
                    raise _LineError("R, I, J, K words all missing for arc", motion_keys)
                if vr is not None and ijk_flag:
                    raise _LineError("Mixed radius-IJK format for arc (R with I, J or K)", (("L", "R", 1),))
                if inverse_time:
                    if vf is None:
                        raise _LineError("F word missing with inverse time arc move", motion_keys)
                    if vf == 0.0:
                        raise _LineError("Zero F word with inverse time arc move", (("L", "F", 1),))
                elif feed_rate == 0.0:
                    raise _LineError("Cannot make arc with zero feed rate (no F word since the start "
                                     "or since the last G94)", motion_keys)
                a1, a2 = _PLANE_AXES[normal]
                plane = _PLANE_NAMES[normal]
                words_axes = (x, y, z)
                offsets = (vi, vj, vk)
                if ijk_flag:
                    if offsets[normal] is not None:
                        raise _LineError(f"{_OFFSET[normal]} word given for arc in {plane} plane",
                                         (("L", _OFFSET[normal], 1),))
                    o1, o2 = offsets[a1], offsets[a2]
                    if o1 is None or o2 is None:
                        if ijk_absolute:
                            missing = _OFFSET[a1] if o1 is None else _OFFSET[a2]
                            raise _LineError(f"{missing} word missing in absolute center arc (G90.1)", motion_keys)
                        o1 = 0.0 if o1 is None else o1
                        o2 = 0.0 if o2 is None else o2
                elif words_axes[a1] is None and words_axes[a2] is None:
                    pair = sorted((_AXIS[a1], _AXIS[a2]))
                    raise _LineError(f"{pair[0]} and {pair[1]} words missing for arc in {plane} plane "
                                     "(a radius-format arc cannot be a full circle)", motion_keys)
                cur = (cx, cy, cz)
                if absolute:
                    ex = cx if x is None else x * scale
                    ey = cy if y is None else y * scale
                    ez = cz if z is None else z * scale
                else:
                    ex = cx if x is None else cx + x * scale
                    ey = cy if y is None else cy + y * scale
                    ez = cz if z is None else cz + z * scale
                end = (ex, ey, ez)
                s1, s2 = cur[a1], cur[a2]
                e1, e2 = end[a1], end[a2]
                if ijk_flag:
                    if ijk_absolute:
                        c1, c2 = o1 * scale, o2 * scale
                    else:
                        c1, c2 = s1 + o1 * scale, s2 + o2 * scale
                    r1 = math.hypot(c1 - s1, c2 - s2)
                    r2 = math.hypot(c1 - e1, c2 - e2)
                    n1, n2 = _AXIS[a1], _AXIS[a2]
                    where = (f"start=({n1}{_fmt(s1 / scale)},{n2}{_fmt(s2 / scale)}) "
                             f"center=({n1}{_fmt(c1 / scale)},{n2}{_fmt(c2 / scale)}) "
                             f"end=({n1}{_fmt(e1 / scale)},{n2}{_fmt(e2 / scale)}) "
                             f"r1={_fmt(r1 / scale)} r2={_fmt(r2 / scale)}")
                    if r1 < RADIUS_TOLERANCE_MM or r2 < RADIUS_TOLERANCE_MM:
                        raise _LineError(f"Zero-radius arc: {where}", motion_keys)
                    tol = (CENTER_ARC_TOLERANCE_INCH if inch else CENTER_ARC_TOLERANCE_MM) * scale
                    abs_err = abs(r1 - r2)
                    rel_err = abs_err / max(r1, r2)
                    if abs_err > 100.0 * tol or (rel_err > SPIRAL_RELATIVE_TOLERANCE and abs_err > tol):
                        raise _LineError(
                            f"Radius to end of arc differs from radius to start: {where} "
                            f"abs_err={abs_err / scale:.4g} rel_err={rel_err * 100:.4f}%", motion_keys)
                else:
                    if e1 == s1 and e2 == s2:
                        raise _LineError("Current point same as end point of arc (a radius-format arc "
                                         "cannot be a full circle)", motion_keys)
                    radius = abs(vr) * scale
                    m1, m2 = (e1 + s1) / 2.0, (e2 + s2) / 2.0
                    half = math.hypot(m1 - e1, m2 - e2)
                    if half - radius > RADIUS_TOLERANCE_MM:
                        raise _LineError(
                            f"Arc radius too small to reach end point: R{abs(vr):g} but the end is "
                            f"{2 * half / scale:.4f} away", (("L", "R", 1),))
                    if radius < RADIUS_TOLERANCE_MM:
                        raise _LineError("Zero-radius arc (R is zero)", (("L", "R", 1),))
                    if half / radius > 1.0 - 1e-12:
                        half = radius  # allow a small error for a semicircle (rs274ngc)
                    if (mtb == 20) == (vr > 0):
                        theta = math.atan2(e2 - s2, e1 - s1) - math.pi / 2
                    else:
                        theta = math.atan2(e2 - s2, e1 - s1) + math.pi / 2
                    offset = radius * math.cos(math.asin(half / radius))
                    c1 = m1 + offset * math.cos(theta)
                    c2 = m2 + offset * math.sin(theta)
                center = [cx, cy, cz]  # the normal coordinate stays the start's
                center[a1] = c1
                center[a2] = c2
                rec.extend((ARC_CW if mtb == 20 else ARC_CCW, ex, ey, ez,
                            nan if inverse_time else feed_rate / 60.0, lineno, normal))
                arcs.extend((nblk, center[0], center[1], center[2], turns))
                if inverse_time:
                    extras.extend((nblk, 1.0, 60.0 / vf))
                nblk += 1
                cx, cy, cz = ex, ey, ez
                motion_mode = mtb
            elif mtb == 800:
                motion_mode = 800

            if m_stop is not None:
                if m_stop == 0 or m_stop == 1:
                    rec.extend((STOP, cx, cy, cz, nan, lineno, normal))
                    nblk += 1
                else:
                    break  # M2 / M30: the rest of the file is not read
    except _LineError as exc:
        raise GCodeError(exc.message, filename, lineno, _column(s, exc.keys, block_delete)) from None
    except _LexError as exc:
        raise GCodeError(exc.message, filename, lineno, exc.column) from None

    lines.clear()  # the per-line strings are the largest transient; free them before the arrays
    return _build(rec, arcs, extras, nblk, start, filename, warnings)


def _build(rec, arcs, extras, n, start, filename, warnings) -> Program:
    """Numpy columns from the block buffers; checks the coordinates are sane numbers."""
    if n == 0:
        return Program.empty(filename=filename) if not warnings else Program.from_columns(
            filename=filename, warnings=warnings)
    table = np.frombuffer(rec, dtype=np.float64).reshape(n, 7)
    end = np.ascontiguousarray(table[:, 1:4])
    start_col = np.empty((n, 3))
    start_col[0] = start
    start_col[1:] = end[:-1]
    center = np.zeros((n, 3))
    turns = np.zeros(n, dtype=np.int32)
    if len(arcs):
        a = np.frombuffer(arcs, dtype=np.float64).reshape(-1, 5)
        ai = a[:, 0].astype(np.intp)
        center[ai] = a[:, 1:4]
        turns[ai] = a[:, 4].astype(np.int32)
    dwell = np.zeros(n)
    block_time = np.full(n, np.nan)
    if len(extras):
        e = np.frombuffer(extras, dtype=np.float64).reshape(-1, 3)
        ei = e[:, 0].astype(np.intp)
        is_time = e[:, 1] == 1.0
        dwell[ei[~is_time]] = e[~is_time, 2]
        block_time[ei[is_time]] = e[is_time, 2]
    line = table[:, 5].astype(np.int32)
    bad = ~(np.isfinite(end).all(axis=1) & (np.abs(end) <= MAX_COORDINATE_MM).all(axis=1)
            & np.isfinite(center).all(axis=1) & (np.abs(center) <= MAX_COORDINATE_MM).all(axis=1))
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        raise GCodeError(f"coordinate out of range (beyond ±{MAX_COORDINATE_MM:g} mm or not finite)",
                         filename, int(line[k]), 1)
    program = Program.from_columns(
        filename=filename,
        warnings=warnings,
        motion=table[:, 0].astype(np.int8),
        start=start_col,
        end=end,
        center=center,
        normal_axis=table[:, 6].astype(np.int8),
        turns=turns,
        feed=np.ascontiguousarray(table[:, 4]),
        block_time=block_time,
        dwell=dwell,
        line=line,
    )
    return program
