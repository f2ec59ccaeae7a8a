"""
The supervisor's verdict line under the swarm launcher: a verdict, then its remarks.

``RESULT ok | tainted: ... | not reproducible: ...`` is what the launcher parses; whatever text a
reason or a remark holds, the parse gives it back and never mistakes one part for another.
"""

import pytest

from thymio_adapt.ros import protocol


@pytest.fixture
def under_launcher(monkeypatch):
    monkeypatch.setattr(protocol, "for_launcher", lambda: True)


def result_line(capsys) -> str:
    (line,) = [x for x in capsys.readouterr().out.splitlines() if x.startswith("RESULT ")]
    return line[len("RESULT "):]


@pytest.mark.parametrize(
    "failure, tainted, unsure",
    [
        (None, "", ""),
        (None, "/intruder writes on /swarm/memome, which only /a/social may", ""),
        ("deadline of 5 s reached", "", "broadcasts never delivered, taken as lost by a (2)"),
        ("a | b  reason\nwith lines", "x | tainted: y", "z | not reproducible: w"),
    ],
)
def test_the_verdict_and_its_remarks_come_back_apart(under_launcher, capsys, failure, tainted,
                                                     unsure):
    protocol.report_result(None, failure, tainted=tainted, not_reproducible=unsure)
    verdict, remarks = protocol.parse_remarks(result_line(capsys))
    assert verdict == ("ok" if failure is None else "failed " + " ".join(failure.split())
                       .replace(" | ", "; "))
    want = {k: v.replace(" | ", "; ") for k, v in
            (("tainted", tainted), ("not reproducible", unsure)) if v}
    assert remarks == want


def test_outside_the_launcher_the_verdict_goes_to_the_log(monkeypatch):
    monkeypatch.setattr(protocol, "for_launcher", lambda: False)
    lines = []

    class Log:
        info = error = lines.append

    protocol.report_result(Log, None, tainted="w")
    protocol.report_result(Log, "why")
    assert lines == ["run finished: ok | tainted: w", "run failed: why"]
