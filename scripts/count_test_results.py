#!/usr/bin/env python3
"""Counts the JUnit XML results of gtest and rostest under a folder.

Prints "passed failed skipped" on the first line, then one line per failed
test case ("suite.case (file)"). A result file that cannot be parsed, or a
suite-level error without test cases, counts as one failure.
"""
import os
import sys
import xml.etree.ElementTree as ET


def main(root):
    passed = failed = skipped = 0
    lines = []
    for folder, _, files in os.walk(root):
        for name in sorted(files):
            if not name.endswith(".xml"):
                continue
            path = os.path.join(folder, name)
            try:
                tree = ET.parse(path)
            except ET.ParseError as e:
                failed += 1
                lines.append("%s: unreadable result file (%s)" % (path, e))
                continue
            suites = tree.getroot()
            cases = list(suites.iter("testcase"))
            if not cases:
                errors = int(suites.get("errors", 0) or 0) + int(suites.get("failures", 0) or 0)
                if errors:
                    failed += 1
                    lines.append("%s: test did not run" % name)
                continue
            for case in cases:
                label = "%s.%s (%s)" % (case.get("classname", "?"), case.get("name", "?"), name)
                if case.find("failure") is not None or case.find("error") is not None:
                    failed += 1
                    lines.append(label)
                elif case.find("skipped") is not None or case.get("status") == "notrun" \
                        or case.get("result") == "skipped":
                    skipped += 1
                else:
                    passed += 1
    if not os.path.isdir(root):
        failed += 1
        lines.append("no test results in %s" % root)
    print(passed, failed, skipped)
    for line in lines:
        print(line)


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "build/test_results")
