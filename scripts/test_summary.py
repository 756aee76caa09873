#!/usr/bin/env python3
"""Counts test cases in catkin's JUnit result files and prints `N passed, N failed`.

Each failed case is printed with the head of its failure message (the first MESSAGE_LINES
lines), so that a CI log, which outlives the clone and its result files, says why it failed.
Exits 1 if any test failed or errored, or if no result file was found at all.
"""
import pathlib
import sys
import xml.etree.ElementTree as ET

MESSAGE_LINES = 40


def failure_text(element) -> str:
    """A failure's or error's message: its attribute and its text, without repeats."""
    parts = [p.strip() for p in (element.get("message", ""), element.text or "") if p and p.strip()]
    if len(parts) == 2 and parts[0] in parts[1]:
        parts = parts[1:]
    return "\n".join(parts)


def main(results_dir: str) -> int:
    passed = failed = skipped = 0
    files = sorted(pathlib.Path(results_dir).rglob("*.xml"))
    failures = []
    for path in files:
        try:
            root = ET.parse(path).getroot()
        except ET.ParseError as e:
            failed += 1
            failures.append(f"{path.name}: unreadable result file ({e})")
            continue
        for case in root.iter("testcase"):
            name = f"{case.get('classname', '')}.{case.get('name', '')}"
            bad = [e for e in case if e.tag in ("failure", "error")]
            if bad:
                failed += 1
                lines = "\n".join(failure_text(e) for e in bad).splitlines()
                if len(lines) > MESSAGE_LINES:
                    lines = lines[:MESSAGE_LINES] + [f"... ({len(lines) - MESSAGE_LINES} more lines in {path})"]
                failures.append("\n".join([f"{name} ({path.name})"] + ["    " + l for l in lines]))
            elif case.find("skipped") is not None or case.get("status") == "notrun":
                skipped += 1
            else:
                passed += 1
    for f in failures:
        print(f"FAILED: {f}")
    if not files:
        print("no test result files found", file=sys.stderr)
    if skipped:
        print(f"{skipped} skipped (each says why in its result file)")
    print(f"{passed} passed, {failed} failed")
    return 0 if files and failed == 0 else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
