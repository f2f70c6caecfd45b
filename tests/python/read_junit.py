"""Independent reader of urbanscan's JUnit XML: parses it with the standard library and
prints one JSON object with the counts it finds (suites, cases, failures, skipped) and the
attributes the root declares."""
import json
import sys
import xml.etree.ElementTree as ET

root = ET.parse(sys.argv[1]).getroot()
assert root.tag == "testsuites", root.tag
cases = root.findall("./testsuite/testcase")
print(json.dumps({
    "suites": len(root.findall("./testsuite")),
    "cases": len(cases),
    "failures": sum(1 for c in cases if c.find("failure") is not None),
    "skipped": sum(1 for c in cases if c.find("skipped") is not None),
    "declared": {k: root.get(k) for k in ("tests", "failures", "skipped")},
    "failed_names": [c.get("classname") + ": " + c.get("name") for c in cases if c.find("failure") is not None],
}))
