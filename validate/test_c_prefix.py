"""C symbol prefixes against the names of the C and POSIX headers.

The generated C defines upper-case macros ``PREFIX + NAME`` and lower-case functions and
types ``prefix + name``. Every name it defines is read from the committed tree and the batch
template (with the default prefix replaced); every identifier and macro that the C11
standard headers declare (glibc, ``_GNU_SOURCE``: the widest set, M_PI included) is read from
the compiler's preprocessor. For every prefix of one letter or one letter and a digit or two
letters, a prefix whose names meet a header's is refused by the robot-file validation in
one line naming the key (the rule, derive/robot.py, is written as reserved name spaces; this
test checks it against the headers themselves).
"""
from __future__ import annotations

import itertools
import re
import string
import subprocess
from pathlib import Path

import pytest

try:  # works with or without validate/__init__.py
    from validate import cbuild
except ImportError:  # pragma: no cover
    import cbuild

import hybrid8
from hybrid8.robot import RobotFileError, load_robot

HEADERS = ("assert complex ctype errno fenv float inttypes iso646 limits locale math setjmp signal "
           "stdalign stdarg stdatomic stdbool stddef stdint stdio stdlib stdnoreturn string "
           "tgmath threads time uchar wchar wctype unistd fcntl pthread dlfcn sys/types "
           "sys/stat sys/time").split()
ROOT = Path(__file__).resolve().parents[1]


def _generated_names() -> tuple[set[str], set[str]]:
    """(upper-case suffixes after H8_, lower-case suffixes after h8_) of every name the
    generated C, its CMake file and the batch template define."""
    texts = [p.read_text(encoding="utf-8") for p in sorted(hybrid8.c_sources().iterdir())
             if p.is_file()]
    upper = set().union(*(re.findall(r"\bH8_(\w+)", t) for t in texts))
    lower = set().union(*(re.findall(r"\bh8_(\w+)", t) for t in texts))
    template = (ROOT / "templates" / "c" / "robot_batch.c.jinja").read_text(encoding="utf-8")
    upper |= set(re.findall(r"\{\{ PREFIX \}\}(\w+)", template))
    lower |= set(re.findall(r"\{\{ prefix \}\}(\w+)", template))
    lower |= {f"batch_{name}" for name in lower if not name.startswith("batch_")}
    return upper, lower


@pytest.fixture(scope="module")
def header_names() -> set[str]:
    cc = cbuild.default_cc()
    if cbuild.missing(cc):
        pytest.skip(f"no C compiler ({cc!r})")
    source = "".join(f"#include <{name}.h>\n" for name in HEADERS)
    macros = subprocess.run([cc, "-D_GNU_SOURCE", "-E", "-dM", "-x", "c", "-"], input=source,
                            capture_output=True, text=True, timeout=120, check=True).stdout
    tokens = subprocess.run([cc, "-D_GNU_SOURCE", "-E", "-x", "c", "-"], input=source,
                            capture_output=True, text=True, timeout=120, check=True).stdout
    names = set(re.findall(r"^#define\s+(\w+)", macros, re.M))
    names |= set(re.findall(r"\b[A-Za-z_]\w*\b", "\n".join(
        line for line in tokens.splitlines() if not line.startswith("#"))))
    assert {"M_PI", "FP_NAN", "sin", "size_t", "EDOM"} <= names     # the probe works
    return names


def _candidates() -> list[str]:
    letters, digits = string.ascii_lowercase, string.digits
    return ([f"{a}_" for a in letters] + [f"{a}{b}_" for a, b in itertools.product(letters, digits)]
            + [f"{a}{b}_" for a, b in itertools.product(letters, letters)])


def _collisions(prefix: str, header_names: set[str], upper: set[str], lower: set[str]) -> set[str]:
    names = {prefix.upper() + name for name in upper} | {prefix + name for name in lower}
    return names & header_names


def _refusal(prefix: str) -> str | None:
    try:
        load_robot(prefix=prefix)
    except RobotFileError as error:
        return str(error)
    return None


def test_generated_names_are_read():
    upper, lower = _generated_names()
    assert {"PI", "E_SINGULAR", "FLOAT", "ROBOT_H"} <= upper
    assert {"real", "fk", "serial_rnea", "batch_abi", "batch_real_size", "batch_fk"} <= lower


def test_colliding_prefixes_are_refused(header_names):
    """Every short prefix whose names meet a header's is refused in one line naming the key;
    the default is accepted and meets none."""
    upper, lower = _generated_names()
    colliding = {p: _collisions(p, header_names, upper, lower) for p in _candidates()}
    colliding = {p: names for p, names in colliding.items() if names}
    assert "M_PI" in colliding["m_"]                      # the case that was reported
    assert not _collisions("h8_", header_names, upper, lower) and _refusal("h8_") is None
    for prefix, names in sorted(colliding.items()):
        message = _refusal(prefix)
        assert message is not None, f"{prefix!r} is accepted but defines {sorted(names)}"
        assert len(message.splitlines()) == 1 and "[codegen] prefix" in message, message
        assert repr(prefix) in message


@pytest.mark.parametrize("prefix", ["m_", "r_", "fp_", "math_", "fe_", "lc_", "sig_", "e1_", "ex_",
                                    "dbl_", "flt_", "isa_", "tox_", "strx_", "mema_", "cr_",
                                    "atomic_", "thrd_"])
def test_reserved_name_spaces_are_refused(prefix, tmp_path):
    """The reserved name spaces (also where today's headers define nothing there yet), from
    the robot file as from the keyword, one line naming the file and key."""
    message = _refusal(prefix)
    assert message is not None and len(message.splitlines()) == 1
    assert "[codegen] prefix" in message and "choose another" in message
    robot_file = tmp_path / "mine.toml"
    text = hybrid8.robot.default_robot_text()
    assert 'prefix = "h8_"' in text
    robot_file.write_text(text.replace('prefix = "h8_"', f'prefix = "{prefix}"'), encoding="utf-8")
    with pytest.raises(RobotFileError, match=r"mine\.toml.*\[codegen\] prefix"):
        load_robot(robot_file)


@pytest.mark.parametrize("prefix", ["h8_", "e_", "arm_", "is_", "to_", "str_", "mem_", "robot2_"])
def test_ordinary_prefixes_are_accepted(prefix):
    assert _refusal(prefix) is None
