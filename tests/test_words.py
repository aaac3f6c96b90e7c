"""The repository speaks of the product: no tracker numbers, no names of how the work was organised, no files
outside the repository.

Every text file under vdesign/, tests/, docs/, studies/, benchmarks/, templates/, examples/ and README.md is read
line by line and fails on

- a tracker number: the word issue or item(s) followed by a number (``#`` allowed between);
- the abbreviation the velocity-control paper was once cited by (the paper is cited by its title, and the studies
  are named for their subject, ``docs/references.md``);
- a file outside the repository: the folder ``shared`` one level up, the design and style notes (``DESIGN`` and
  ``STYLE``, markdown files);
- the word *seed* in any sense but a random-number generator's: a line with ``seed``, ``seeds``, ``seeded`` or
  ``seeding`` passes only when it, the line before or the line after names the random-number context (random,
  rng, noise, white, sample, draw, uncertainty, robust, Monte Carlo, LHS, Sobol, PCG64, SALib, numpy, bootstrap),
  or the line uses the word as the option, key or variable it is (``--seed``, ``seed =``, ``seed:``, ``seed(s),``,
  ``seed)``, ``seed + 1``, ``seed 2``, ``.seed``, ``noise_seed``, ``"seed"``, ``seed is None``, ``seed < 0``,
  ``for seed in``, ``same seed``, ``different seed``).

The patterns are spelled so that this file does not match them itself; each is checked on a planted line.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
FOLDERS = ("vdesign", "tests", "docs", "studies", "benchmarks", "templates", "examples")
SUFFIXES = {".py", ".md", ".toml", ".html", ".txt", ".csv", ".cfg", ".ini", ".yml", ".yaml", ".json", ".rst"}

_ABBREVIATION = "eh" + "ss"
FORBIDDEN = {
    "tracker number": re.compile(r"(?i)\b(?:issue|items?)\s+#?\d"),
    "abbreviation of the velocity-control paper": re.compile(rf"(?i)(?<![a-z]){_ABBREVIATION}(?![a-z])"),
    "file outside the repository": re.compile(r"\.\./shared|\bDESIGN\.md\b|\bSTYLE\.md\b"),
}
SEED = re.compile(r"(?i)\bseed(?:s|ed|ing)?\b")
RANDOM_CONTEXT = re.compile(
    r"(?i)random|\brng\b|noise|white|sampl|\bdraws?\b|uncertaint|robust|monte|\blhs\b|sobol|pcg64|salib|numpy"
    r"|bootstrap"
)
SEED_AS_NAME = re.compile(
    r"--seed|\bseeds?\s*[=:,)+\]}]|\bseeds?\s+\d|[._\"'`]seed|seed[\"'`]|\bseed is (?:not )?None|\bseed < 0"
    r"|\bfor seed in\b|same seed|different seed"
)


def problems(line: str, before: str = "", after: str = "") -> list[str]:
    """What is wrong with one line of text (empty: nothing), ``before`` and ``after`` the lines beside it."""
    found = [name for name, pattern in FORBIDDEN.items() if pattern.search(line)]
    if SEED.search(line) and not SEED_AS_NAME.search(line):
        if not any(RANDOM_CONTEXT.search(text) for text in (before, line, after)):
            found.append("seed outside a random-number context")
    return found


def _files() -> list[Path]:
    out = [ROOT / "README.md"]
    for folder in FOLDERS:
        out += [p for p in sorted((ROOT / folder).rglob("*")) if p.is_file() and p.suffix in SUFFIXES]
    return [p for p in out if "__pycache__" not in p.parts]


@pytest.mark.parametrize(
    ("line", "problem"),
    [
        ("# see " + "iss" + "ue 21, " + "it" + "em 4", "tracker number"),
        ("(" + "iss" + "ue #7)", "tracker number"),
        (f"the {_ABBREVIATION.upper()} rig's pump (eq 15)", "abbreviation of the velocity-control paper"),
        (f"studies/{_ABBREVIATION}_pump_velocity.toml", "abbreviation of the velocity-control paper"),
        ("as ../" + "shared/notes.md says", "file outside the repository"),
        ("conventions of DESIGN" + ".md", "file outside the repository"),
        ("the seed documents give the pump's geometry", "seed outside a random-number context"),
        ("one of the seeds' subjects", "seed outside a random-number context"),
    ],
)
def test_each_rule_finds_a_planted_line(line: str, problem: str) -> None:
    assert problem in problems(line)


@pytest.mark.parametrize(
    "line",
    [
        "seed = 1",
        "    seed : int",
        "`--seed S` draws the same samples",
        "the check re-samples 2000 with seed 2",
        "optional seeded `position_noise`",
        "rec['check_seed'] = check.seed",
        "The same seed gives the same run (bytes); a different seed another",
        "the velocity-control paper eq 14; an electro-hydraulic servo system",
    ],
)
def test_the_random_number_seed_and_the_subjects_pass(line: str) -> None:
    assert problems(line) == []


def test_the_repository_speaks_of_the_product() -> None:
    found = []
    for path in _files():
        lines = path.read_text(encoding="utf-8", errors="replace").splitlines()
        for i, line in enumerate(lines):
            beside = (lines[i - 1] if i else "", lines[i + 1] if i + 1 < len(lines) else "")
            where = f"{path.relative_to(ROOT).as_posix()}:{i + 1}"
            found += [f"{where}: {p}: {line.strip()[:100]}" for p in problems(line, *beside)]
    assert not found, "\n".join(found)
