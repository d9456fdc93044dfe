"""The summary and stats lines dswmpc-sim prints."""

import re


def _num(pattern, text, what):
    m = re.search(pattern, text)
    assert m, f"no '{what}' in:\n{text}"
    return m.group(1)


def run_line(text):
    """`dswmpc   SSE 8.9639  violations 0 ...` of `dswmpc-sim run`."""
    return {
        "sse": float(_num(r"SSE ([0-9.eE+-]+)", text, "SSE")),
        "violations": int(_num(r"violations (\d+)", text, "violations")),
        "fallbacks": int(_num(r"fallbacks (\d+)", text, "fallbacks")),
    }


PLANT_RE = re.compile(
    r"plant: (?P<ticks>\d+) ticks, SSE (?P<sse>[0-9.eE+-]+|NaN|inf), violations (?P<violations>\d+), "
    r"actuations missing (?P<missing>\d+) late (?P<late>\d+) duplicated (?P<duplicated>\d+), "
    r"frames rejected (?P<rejected>\d+) \([^)]*\), unknown ids (?P<unknown_ids>\d+), "
    r"restarts (?P<restarts>\d+) \((?P<restarts_failed>\d+) without a plan\), "
    r"ticks on the deadline (?P<deadline_ticks>\d+), "
    r"error frames (?P<error_frames>\d+), frames dropped (?P<dropped>\d+), "
    r"rejoins (?P<rejoins>\d+) \((?P<rejoins_refused>\d+) refused\)"
)

NODE_RE = re.compile(
    r"node (?P<id>\d+): (?P<steps>\d+) steps \((?P<forced>\d+) forced\), frames used (?P<used>\d+) "
    r"ignored (?P<ignored>\d+) stale (?P<stale>\d+) early (?P<early>\d+) rejected (?P<rejected>\d+) \([^)]*\), re-plans (?P<replans>\d+) "
    r"\((?P<replans_late>\d+) late\), error frames (?P<error_frames>\d+), frames dropped (?P<dropped>\d+), "
    r"send errors (?P<send_errors>\d+), rejoins (?P<rejoins>\d+)"
)


def _parse(regex, text, what):
    m = regex.search(text)
    assert m, f"no {what} stats line in:\n{text}"
    return {k: (float(v) if k == "sse" else int(v)) for k, v in m.groupdict().items()}


def plant_line(text):
    return _parse(PLANT_RE, text, "plant")


def node_line(text):
    return _parse(NODE_RE, text, "node")
