#!/usr/bin/env python3
"""Counts test cases in catkin's JUnit result files and prints `N passed, N failed`.

Exits 1 if any test failed or errored, or if no result file was found at all.
"""
import pathlib
import sys
import xml.etree.ElementTree as ET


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
            if case.find("failure") is not None or case.find("error") is not None:
                failed += 1
                failures.append(name)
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
