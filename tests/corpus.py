"""Where the tests find the LinuxCNC corpus of real programs, and how they skip without it.

The corpus is not part of the repository: it lives in ``../shared/corpus/linuxcnc`` beside
the checkout (see tests/README.md). Where it is absent, the tests that read it skip, and
the skip reason says where they looked and why.
"""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CORPUS = ROOT.parent / "shared" / "corpus" / "linuxcnc"
PRESENT = CORPUS.is_dir()
REASON = (f"the LinuxCNC corpus is not at {CORPUS}: it lives outside the repository "
          "(../shared/corpus/linuxcnc beside the checkout; tests/README.md), so the tests of real programs skip")

#: Skips a test where the corpus is absent, saying so.
needs_corpus = pytest.mark.skipif(not PRESENT, reason=REASON)


def programs(pattern: str = "*.ngc", bad: bool | None = None) -> list:
    """The corpus programs matching ``pattern`` (``bad``: only the ``bad-*`` ones, or none of
    them), as parameters. Without the corpus, one parameter that skips with :data:`REASON`
    (rather than pytest's "got empty parameter set", which names no cause)."""
    if not PRESENT:
        return [pytest.param(None, id="corpus-absent", marks=needs_corpus)]
    found = sorted(CORPUS.glob(pattern))
    if bad is not None:
        found = [p for p in found if p.name.startswith("bad-") == bad]
    return [pytest.param(p, id=p.name) for p in found]
