# SPDX-License-Identifier: MIT
"""MISRA C:2012 gate: run cppcheck's misra addon over C sources and fail on
every finding that no deviation covers, and on every deviation place that no
longer matches a finding (a stale deviation).

The deviations file is TOML (format: see firmware/core/misra-deviations.toml,
whose header documents it). A place names a file glob and, optionally, the
function the finding is in, a code snippet (substring) and/or a pattern
(Python regular expression) that the finding's source line must contain;
never a bare line number (those rot with every edit).

Exit status: 0 clean, 1 findings not covered or stale deviations (one line
each on stdout), 2 bad input (deviations file, flags) or cppcheck failed.
"""

from __future__ import annotations

import argparse
import fnmatch
import logging
import re
import subprocess
import sys
import tomllib
import xml.etree.ElementTree as ET
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

LOG = logging.getLogger("check_misra")
HERE = Path(__file__).resolve().parent
ADDON_JSON = HERE / "misra.json"
# The addon checks rules only (no directives): N.M.
RULE_RE = re.compile(r"^\d+\.\d+$")
MISRA_ID_RE = re.compile(r"^misra-c2012-(\d+\.\d+)$")
PLACE_KEYS = {"file", "function", "snippet", "pattern"}
DEVIATION_KEYS = {"rule", "summary", "reason", "places"}
# cppcheck's own notes that do not mean the analysis failed.
BENIGN_IDS = {"missingIncludeSystem", "checkersReport", "unmatchedSuppression"}


class InputError(Exception):
    """Bad input from outside: reported as one line, exit status 2."""


@dataclass(frozen=True)
class Finding:
    rule: str
    file: str
    line: int
    text: str
    function: str | None


@dataclass
class Place:
    file: str
    function: str | None = None
    snippet: str | None = None
    pattern: re.Pattern[str] | None = None
    hits: int = 0

    def matches(self, f: Finding) -> bool:
        if not fnmatch.fnmatchcase(f.file, self.file):
            return False
        if self.function is not None and (f.function is None or not fnmatch.fnmatchcase(f.function, self.function)):
            return False
        if self.snippet is not None and self.snippet not in f.text:
            return False
        return self.pattern is None or self.pattern.search(f.text) is not None

    def describe(self) -> str:
        parts = [f"file={self.file!r}"]
        if self.function is not None:
            parts.append(f"function={self.function!r}")
        if self.snippet is not None:
            parts.append(f"snippet={self.snippet!r}")
        if self.pattern is not None:
            parts.append(f"pattern={self.pattern.pattern!r}")
        return ", ".join(parts)


@dataclass
class Deviation:
    rule: str
    summary: str
    reason: str
    places: list[Place] = field(default_factory=list)


@dataclass
class Deviations:
    exclude: list[str]
    deviations: list[Deviation]


def _str(table: dict, key: str, where: str, required: bool = True) -> str | None:
    val = table.get(key)
    if val is None:
        if required:
            raise InputError(f"{where}: missing '{key}'")
        return None
    if not isinstance(val, str) or not val.strip():
        raise InputError(f"{where}: '{key}' must be a non-empty string")
    return val


def load_deviations(path: Path) -> Deviations:
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise InputError(f"{path}: {exc.strerror}") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: not valid TOML: {exc}") from None
    unknown = set(data) - {"scope", "deviation"}
    if unknown:
        raise InputError(f"{path}: unknown top-level key(s) {sorted(unknown)}")
    scope = data.get("scope", {})
    if not isinstance(scope, dict):
        raise InputError(f"{path}: [scope] must be a table")
    unknown = set(scope) - {"exclude", "reason"}
    if unknown:
        raise InputError(f"{path}: [scope]: unknown key(s) {sorted(unknown)}")
    exclude = scope.get("exclude", [])
    if not isinstance(exclude, list) or not all(isinstance(g, str) and g for g in exclude):
        raise InputError(f"{path}: scope.exclude must be a list of file globs")
    if exclude:
        _str(scope, "reason", f"{path}: [scope]")
    devs: list[Deviation] = []
    raw = data.get("deviation", [])
    if not isinstance(raw, list):
        raise InputError(f"{path}: 'deviation' must be an array of tables ([[deviation]])")
    for i, d in enumerate(raw, 1):
        where = f"{path}: deviation #{i}"
        if not isinstance(d, dict):
            raise InputError(f"{where}: must be a table")
        unknown = set(d) - DEVIATION_KEYS
        if unknown:
            raise InputError(f"{where}: unknown key(s) {sorted(unknown)}")
        rule = _str(d, "rule", where)
        assert rule is not None
        if not RULE_RE.match(rule):
            raise InputError(f"{where}: rule {rule!r} is not 'N.M'")
        where = f"{path}: deviation #{i} (rule {rule})"
        summary = _str(d, "summary", where)
        reason = _str(d, "reason", where)
        assert summary is not None and reason is not None
        places_raw = d.get("places")
        if not isinstance(places_raw, list) or not places_raw:
            raise InputError(f"{where}: 'places' must be a non-empty list")
        places = []
        for p in places_raw:
            if not isinstance(p, dict):
                raise InputError(f"{where}: each place must be a table {{ file = ..., function = ..., snippet = ... }}")
            unknown = set(p) - PLACE_KEYS
            if unknown:
                raise InputError(f"{where}: place key(s) {sorted(unknown)} not allowed (line numbers rot: "
                                 "use function or snippet)")
            file_glob = _str(p, "file", where)
            assert file_glob is not None
            regex = _str(p, "pattern", where, required=False)
            try:
                compiled = re.compile(regex) if regex is not None else None
            except re.error as exc:
                raise InputError(f"{where}: pattern {regex!r} is not a valid regular expression: {exc}") from None
            places.append(Place(file=file_glob, function=_str(p, "function", where, required=False),
                                snippet=_str(p, "snippet", where, required=False), pattern=compiled))
        devs.append(Deviation(rule=rule, summary=summary, reason=reason, places=places))
    return Deviations(exclude=list(exclude), deviations=devs)


# ---- which function a line is in, from the source text -----------------------------------
_TOKEN_RE = re.compile(r"/\*.*?\*/|//[^\n]*|\"(?:\\.|[^\"\\\n])*\"|'(?:\\.|[^'\\\n])*'", re.DOTALL)
_FUNC_HEAD_RE = re.compile(r"([A-Za-z_]\w*)\s*\([^;{}()]*(?:\([^;{}()]*\)[^;{}()]*)*\)\s*$")


def _blank(m: re.Match[str]) -> str:
    # Keep newlines so line numbers stay right.
    return re.sub(r"[^\n]", " ", m.group(0))


def function_spans(text: str) -> list[tuple[str, int, int]]:
    """(name, first line, last line) of every function definition at file scope."""
    code = _TOKEN_RE.sub(_blank, text)
    code = re.sub(r"^[ \t]*#(?:[^\n]*\\\n)*[^\n]*", _blank, code, flags=re.MULTILINE)
    spans: list[tuple[str, int, int]] = []
    depth = 0
    start = 0
    name: str | None = None
    last_stmt_end = 0
    for i, ch in enumerate(code):
        if ch == "{":
            if depth == 0:
                head = code[last_stmt_end:i]
                m = _FUNC_HEAD_RE.search(head)
                name = m.group(1) if m else None
                start = code.count("\n", 0, last_stmt_end + (m.start() if m else 0)) + 1
            depth += 1
        elif ch == "}":
            depth -= 1
            if depth == 0:
                if name is not None:
                    spans.append((name, start, code.count("\n", 0, i) + 1))
                last_stmt_end = i + 1
        elif ch == ";" and depth == 0:
            last_stmt_end = i + 1
    return spans


class SourceIndex:
    """Lines and function spans of the analysed files, read once each."""

    def __init__(self, root: Path) -> None:
        self.root = root
        self._lines: dict[str, list[str]] = {}
        self._spans: dict[str, list[tuple[str, int, int]]] = {}

    def _load(self, rel: str) -> None:
        if rel in self._lines:
            return
        try:
            text = (self.root / rel).read_text(encoding="utf-8", errors="replace")
        except OSError:
            text = ""
        self._lines[rel] = text.splitlines()
        self._spans[rel] = function_spans(text)

    def line(self, rel: str, n: int) -> str:
        self._load(rel)
        lines = self._lines[rel]
        return lines[n - 1].strip() if 0 < n <= len(lines) else ""

    def function(self, rel: str, n: int) -> str | None:
        self._load(rel)
        for name, first, last in self._spans[rel]:
            if first <= n <= last:
                return name
        return None


# ---- cppcheck ------------------------------------------------------------------------------
def run_cppcheck(root: Path, sources: list[str], includes: list[str], defines: list[str], std: str,
                 xml_out: Path) -> None:
    xml_out.parent.mkdir(parents=True, exist_ok=True)
    cmd = ["cppcheck", "--quiet", f"--std={std}", f"--addon={ADDON_JSON}", "--xml", f"--output-file={xml_out}",
           # a project header not found is an error (the analysis would be
           # of other code); the C library's headers are cppcheck's own.
           "--enable=missingInclude", "--suppress=missingIncludeSystem"]
    cmd += [f"-I{i}" for i in includes] + [f"-D{d}" for d in defines] + sources
    LOG.debug("running %s", " ".join(cmd))
    try:
        res = subprocess.run(cmd, cwd=root, capture_output=True, text=True)
    except FileNotFoundError:
        raise InputError("cppcheck not found (Debian package cppcheck, tools/debian-packages.txt)") from None
    if res.returncode != 0 or "Traceback" in res.stderr or "Bailing out" in res.stderr:
        tail = (res.stderr.strip().splitlines() or ["(no output)"])[-1]
        raise InputError(f"cppcheck failed (exit {res.returncode}): {tail}")


def read_findings(xml_path: Path, index: SourceIndex) -> tuple[list[Finding], list[str]]:
    """The misra findings, and one line per cppcheck error that means the analysis is not trustworthy."""
    try:
        root = ET.parse(xml_path).getroot()
    except (OSError, ET.ParseError) as exc:
        raise InputError(f"{xml_path}: not a cppcheck XML report: {exc}") from None
    if root.tag != "results" or root.find("errors") is None:
        raise InputError(f"{xml_path}: not a cppcheck XML report (no <results><errors>)")
    findings: set[Finding] = set()
    problems: list[str] = []
    for err in root.iter("error"):
        eid = err.get("id", "")
        loc = err.find("location")
        file = loc.get("file", "?") if loc is not None else "?"
        line = int(loc.get("line", "0")) if loc is not None else 0
        m = MISRA_ID_RE.match(eid)
        if m:
            findings.add(Finding(rule=m.group(1), file=file, line=line, text=index.line(file, line),
                                 function=index.function(file, line)))
        elif eid not in BENIGN_IDS:
            problems.append(f"{file}:{line}: cppcheck {eid}: {err.get('msg', '')}")
    return sorted(findings, key=lambda f: (f.file, f.line, f.rule)), problems


def _rule_key(rule: str) -> tuple[int, int]:
    a, b = rule.split(".")
    return int(a), int(b)


def check(findings: list[Finding], devs: Deviations, dev_path: str) -> tuple[list[str], Counter, Counter, int]:
    """Lines to fail on, deviated count by rule, excluded count by rule, covered total."""
    out: list[str] = []
    deviated: Counter = Counter()
    excluded: Counter = Counter()
    for f in findings:
        if any(fnmatch.fnmatchcase(f.file, g) for g in devs.exclude):
            excluded[f.rule] += 1
            continue
        covered = False
        for d in devs.deviations:
            if d.rule != f.rule:
                continue
            for p in d.places:
                if p.matches(f):
                    p.hits += 1
                    covered = True
        if covered:
            deviated[f.rule] += 1
        else:
            where = f" (in {f.function})" if f.function else ""
            out.append(f"{f.file}:{f.line}: rule {f.rule}: {f.text}{where}")
    for d in devs.deviations:
        for p in d.places:
            if p.hits == 0:
                out.append(f"{dev_path}: stale deviation: rule {d.rule} at {{{p.describe()}}} matches no finding")
    return out, deviated, excluded, sum(deviated.values())


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="check_misra.py",
        description="Run cppcheck's MISRA C:2012 addon over C sources and check its findings against a "
                    "deviations file: every finding must be covered by a deviation (rule + place), and every "
                    "deviation place must still match a finding. Prints one line per uncovered finding "
                    "(FILE:LINE: rule N.M: source line) or stale deviation, and a summary on stderr.",
        epilog="Exit status: 0 clean, 1 uncovered findings or stale deviations, 2 bad input or cppcheck failure.")
    ap.add_argument("sources", nargs="*", help="C files to analyse (relative to --root)")
    ap.add_argument("--deviations", required=True, type=Path, help="the deviations TOML file")
    ap.add_argument("--root", type=Path, default=Path.cwd(),
                    help="directory that source paths and the deviations' file globs are relative to (default: .)")
    ap.add_argument("-I", dest="includes", action="append", default=[], metavar="DIR",
                    help="include directory, as for the compiler (repeatable)")
    ap.add_argument("-D", dest="defines", action="append", default=[], metavar="NAME[=VALUE]",
                    help="preprocessor definition, as for the compiler (repeatable)")
    ap.add_argument("--std", default="c99", help="C standard for cppcheck (default: c99)")
    ap.add_argument("--xml-out", type=Path, default=Path("build/misra/findings.xml"),
                    help="where cppcheck writes its XML report (default: build/misra/findings.xml under --root)")
    ap.add_argument("--findings", type=Path,
                    help="check this existing cppcheck XML report instead of running cppcheck")
    ap.add_argument("-v", "--verbose", action="store_true", help="log the cppcheck command and per-rule counts")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.DEBUG if args.verbose else logging.INFO, format="misra: %(message)s")

    root = args.root.resolve()
    try:
        if not root.is_dir():
            raise InputError(f"--root {args.root}: not a directory")
        devs = load_deviations(args.deviations)
        if args.findings is not None:
            xml_path = args.findings
        else:
            if not args.sources:
                raise InputError("no sources given (or pass --findings XML)")
            for s in args.sources:
                if not (root / s).is_file():
                    raise InputError(f"{s}: no such source file under {root}")
            xml_path = args.xml_out if args.xml_out.is_absolute() else root / args.xml_out
            run_cppcheck(root, args.sources, args.includes, args.defines, args.std, xml_path)
        findings, problems = read_findings(xml_path, SourceIndex(root))
    except InputError as exc:
        print(f"check_misra: {exc}", file=sys.stderr)
        return 2

    lines, deviated, excluded, _ = check(findings, devs, str(args.deviations))
    lines = problems + lines
    for line in lines:
        print(line)
    total = Counter(f.rule for f in findings)
    LOG.info("%d findings: %d deviated, %d out of scope, %d not covered; %d deviations, %d problem line(s)",
             len(findings), sum(deviated.values()), sum(excluded.values()),
             len(findings) - sum(deviated.values()) - sum(excluded.values()), len(devs.deviations), len(lines))
    for rule in sorted(total, key=_rule_key):
        LOG.debug("rule %-6s %4d found, %4d deviated, %4d out of scope", rule, total[rule], deviated[rule],
                  excluded[rule])
    return 1 if lines else 0


if __name__ == "__main__":
    sys.exit(main())
