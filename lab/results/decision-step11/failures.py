"""Where `decision-nav eval` trials end: the failed step and its reason, counted per trials file.

    python lab/results/decision-step11/failures.py DIR/trials.jsonl[.gz] [...]

Prints, per file and task, counts of `step/reason` over the `decision` trials (`ok` = no step
failed), from each trial's `step_fail:` and `fail_reason:` events.
"""

import collections
import gzip
import json
import sys


def outcome(events: list[str]) -> str:
    step = next((e.split(":", 2)[2] for e in events if ":step_fail:" in e), None)
    reason = next((e.split(":", 2)[2] for e in events if ":fail_reason:" in e), "")
    return "ok" if step is None else f"{step}/{reason}"


def main(paths: list[str]) -> None:
    for path in paths:
        with (gzip.open if path.endswith(".gz") else open)(path, "rt") as f:
            rows = [json.loads(line) for line in f]
        for task in sorted({r["task"] for r in rows}):
            counts = collections.Counter(
                outcome(r["events"]) for r in rows if (r["model"], r["task"]) == ("decision", task)
            )
            print(f"{path} {task}: {dict(sorted(counts.items()))}")


if __name__ == "__main__":
    main(sys.argv[1:])
