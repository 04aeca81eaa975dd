"""The regression check as a JUnit XML file, so that any CI shows each check as a test.

One ``testcase`` per recording and profile (``classname`` the recording, ``name`` the
profile); a changed result is a ``failure`` whose message counts the changed frames and
whose text is the check's report (the frames that changed state, the fields that moved); a
recording that could not be read is an ``error``. The XML is built with ``xml.etree`` and
has no timestamps, so the same check gives the same bytes.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from pathlib import Path

from zsd_replay.atomic import write_text
from zsd_replay.errors import ZsdError
from zsd_replay.replay.check import CheckEntry, CheckReport, CheckStatus
from zsd_replay.replay.regression import format_diff

__all__ = ["SUITE_NAME", "junit_xml", "write_junit"]

SUITE_NAME = "zsd-replay check"


def _message(entry: CheckEntry) -> str:
    """The one-line failure message: what changed, counted."""
    diff = entry.diff
    if diff is None:
        return f"no expected output {entry.expected_file}"
    parts: list[str] = []
    if diff.state_changes:
        frames = ", ".join(str(c.frame) for c in diff.first_state_changes)
        more = ", ..." if diff.state_changes > len(diff.first_state_changes) else ""
        parts.append(
            f"state changed on {diff.state_changes} of {diff.compared_frames} frames "
            f"(frames {frames}{more})"
        )
    if diff.missing_frames or diff.extra_frames:
        parts.append(f"frames: expected {diff.expected_frames}, actual {diff.actual_frames}")
    for drift in diff.drifts:
        parts.append(f"{drift.field} moved on {drift.frames} frames")
    return "; ".join(parts) or "differs"


def _case(entry: CheckEntry) -> ET.Element:
    recording = entry.recording.stem
    case = ET.Element(
        "testcase",
        {
            "classname": f"recordings.{recording}",
            "name": entry.profile or "no profile",
            "file": str(entry.recording),
        },
    )
    if entry.status is CheckStatus.ERROR or (entry.profile is None and entry.failed):
        reason = entry.error or "cannot be checked"
        kind = "RecordingError" if entry.status is CheckStatus.ERROR else "MissingExpected"
        tag = "error" if entry.status is CheckStatus.ERROR else "failure"
        node = ET.SubElement(case, tag, {"message": reason, "type": kind})
        node.text = reason
    elif entry.failed:
        kind = "MissingExpected" if entry.diff is None else "ResultsChanged"
        node = ET.SubElement(case, "failure", {"message": _message(entry), "type": kind})
        if entry.diff is not None:
            node.text = format_diff(entry.diff, origin=entry.recording_start)
    elif entry.diff is not None and entry.diff.note:
        ET.SubElement(case, "system-out").text = entry.diff.note
    return case


def junit_xml(report: CheckReport) -> str:
    """The JUnit XML text of ``report`` (a ``testsuites`` root holding one ``testsuite``)."""
    cases = [_case(e) for e in report.entries]
    failures = sum(1 for c in cases if c.find("failure") is not None)
    errors = sum(1 for c in cases if c.find("error") is not None)
    counts = {"tests": str(len(cases)), "failures": str(failures), "errors": str(errors)}
    root = ET.Element("testsuites", {"name": SUITE_NAME, **counts})
    suite = ET.SubElement(root, "testsuite", {"name": SUITE_NAME, **counts, "skipped": "0"})
    suite.extend(cases)
    for node in root.iter():
        # XML 1.0 has no control characters (a file name may hold one): each is written as
        # its escape, so the file parses and says what the name was.
        node.attrib = {k: _xml_text(v) for k, v in node.attrib.items()}
        if node.text:
            node.text = _xml_text(node.text)
    ET.indent(root)
    body = ET.tostring(root, encoding="unicode")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + body + "\n"


_NOT_XML = re.compile("[\x00-\x08\x0b\x0c\x0e-\x1f\ud800-\udfff\ufffe\uffff]")


def _xml_text(text: str) -> str:
    """``text`` with each character XML 1.0 cannot hold written as its Python escape."""
    return _NOT_XML.sub(lambda m: m.group().encode("unicode_escape").decode("ascii"), text)


def write_junit(report: CheckReport, path: Path) -> None:
    """Write ``junit_xml(report)`` to ``path`` atomically; a failed write is a ``ZsdError``."""
    try:
        write_text(path, junit_xml(report))
    except OSError as err:
        raise ZsdError(f"{path}: cannot write: {err.strerror or err}") from err
