"""The study's web pages as HTML: plain forms, no script, so that any browser (and a reload
at any time) works; every value shown is escaped.
"""

from __future__ import annotations

import datetime
from html import escape
from typing import Sequence

from xar_pipeline.user_study.questionnaire import Item
from xar_pipeline.user_study.study import Step, Study

STYLE = """
:root { --ink: #1d232a; --muted: #5b6670; --line: #d5dbe1; --accent: #1f5fbf; }
* { box-sizing: border-box; }
body { margin: 0; font: 16px/1.5 system-ui, "DejaVu Sans", "Liberation Sans", sans-serif;
       color: var(--ink); background: #fff; }
header { padding: .7em 1.2em; border-bottom: 1px solid var(--line); background: #f9fafb;
         display: flex; gap: 1.5em; align-items: baseline; }
header h1 { font-size: 1.1em; margin: 0; }
header .where { color: var(--muted); }
main { max-width: 980px; margin: 0 auto; padding: 1em 1.2em 3em; }
h2 { font-size: 1.05em; margin: 1.4em 0 .5em; }
.situation { display: flex; gap: 1.4em; flex-wrap: wrap; align-items: flex-start; }
.situation > div { flex: 1 1 22em; }
.situation img { width: 224px; height: 224px; image-rendering: pixelated; }
.panels { display: flex; gap: .8em; flex-wrap: wrap; }
.panels img { width: 224px; }
blockquote { margin: .4em 0; padding: .5em .9em; border-left: 4px solid var(--accent);
             background: #f3f6fb; font-size: 1.05em; }
fieldset { border: 1px solid var(--line); border-radius: 6px; margin: 1em 0; padding: .6em 1em; }
legend { font-weight: 600; float: left; width: 100%; padding: 0 0 .5em; }
legend + * { clear: both; }
.maps { display: flex; gap: 1em; flex-wrap: wrap; }
.maps label { display: flex; flex-direction: column; align-items: center; gap: .3em;
              border: 2px solid transparent; border-radius: 6px; padding: .3em; cursor: pointer; }
.maps label:has(input:checked) { border-color: var(--accent); }
.maps img { width: 168px; height: 168px; }
.scale { display: flex; gap: .7em; align-items: center; flex-wrap: wrap; }
.scale label { display: flex; flex-direction: column; align-items: center; font-size: .9em; }
.scale .end { color: var(--muted); font-size: .9em; flex: 0 0 9em; }
.scale .end:first-child { text-align: right; }
.scale label { min-width: 2em; cursor: pointer; }
.scale input { width: 1.15em; height: 1.15em; }
button { font: inherit; font-weight: 600; padding: .5em 1.6em; border-radius: 4px;
         border: 1px solid var(--accent); background: var(--accent); color: #fff; cursor: pointer; }
table { border-collapse: collapse; font-size: .92em; }
td, th { border-bottom: 1px solid var(--line); padding: .25em .7em; text-align: left; }
.error { color: #b00020; font-weight: 600; }
.note { color: var(--muted); font-size: .9em; }
"""

LETTERS = "ABCDEFGHIJ"


def document(title: str, body: str, where: str = "") -> str:
    return (f'<!doctype html><html lang="en"><head><meta charset="utf-8"><meta name="viewport" '
            f'content="width=device-width, initial-scale=1"><title>{escape(title)}</title>'
            f'<link rel="icon" href="data:,"><style>{STYLE}</style></head><body><header><h1>'
            f'{escape(title)}</h1><span class="where">{escape(where)}</span></header><main>'
            f'{body}</main></body></html>')


def participant_page(study: Study, code: str, step: Step, base: str) -> str:
    """The page of ``step``: the situation, the robot's explanation, the page's questions.
    ``base`` is the study's address; its pictures are at ``base/images/...``, the paths
    study.json gives them in the folder."""
    scenario = study.scenarios[step.visit.scenario]
    participant = study.participant(code)
    robot = scenario["robot"]
    queries = "".join(f"<blockquote>“{escape(q)}”</blockquote>" for q in scenario["queries"])
    explanation = scenario["explanations"][step.visit.condition]
    shown = ""
    if study.medium in ("panels", "both"):
        shown += '<div class="panels">' + "".join(
            f'<img src="{base}/{escape(path)}" alt="panel {n}">'
            for n, path in enumerate(explanation["panels"], start=1)) + "</div>"
    if study.medium in ("sentence", "both"):
        shown += f'<blockquote class="sentence">{escape(explanation["text"])}</blockquote>'
    questions = "".join(_item_html(study, item, step, base) for item in step.items)
    page = study.questionnaire.pages[step.page]
    body = f"""
<h2>The situation</h2>
<div class="situation">
  <img src="{base}/{escape(scenario["situation"])}"
       alt="the room as you know it, with the robot">
  <div><p>This is the room as you know it. The robot is the red triangle; it points the way
  the robot faces. Its next action: <strong>{escape(robot["next_action"])}</strong>.</p>
  <p>You asked the robot:</p>{queries}
  <p class="note">A cell (x,y) is column x from the left of the picture and row y from its
  top, both counted from 0 at the outer wall.</p></div>
</div>
<h2>The robot's explanation</h2>
{shown}
<form method="post" action="">
  <input type="hidden" name="scenario" value="{escape(step.visit.scenario)}">
  <input type="hidden" name="condition" value="{escape(step.visit.condition)}">
  <input type="hidden" name="page" value="{step.page}">
  <h2>{escape(page.title)}</h2>
  {questions}
  <button type="submit">Next</button>
</form>"""
    where = (f"situation {step.position + 1} of {len(participant.visits)}, page "
             f"{step.page + 1} of {len(study.questionnaire.pages)}")
    return document("A robot explains itself", body, where)


def _item_html(study: Study, item: Item, step: Step, base: str) -> str:
    name = escape(item.id)
    if item.kind == "map":
        maps = study.scenarios[step.visit.scenario]["maps"]
        options = "".join(
            f'<label><img src="{base}/{escape(m["image"])}" '
            f'alt="map {LETTERS[i]}"><span><input type="radio" name="{name}" '
            f'value="{escape(m["id"])}" required> map {LETTERS[i]}</span></label>'
            for i, m in enumerate(maps))
        options += (f'<label><span><input type="radio" name="{name}" value="dont_know" '
                    "required> I don't know</span></label>")
        return (f'<fieldset><legend>{escape(item.text)}</legend><div class="maps">{options}'
                "</div></fieldset>")
    points = "".join(f'<label><input type="radio" name="{name}" value="{v}" required>{v}</label>'
                     for v in item.allowed(()))
    return (f'<fieldset><legend>{escape(item.text)}</legend><div class="scale"><span '
            f'class="end">{escape(item.low)}</span>{points}<span class="end">'
            f"{escape(item.high)}</span></div></fieldset>")


def finished_page(message: str) -> str:
    return document("A robot explains itself", f"<h2>Thank you</h2><p>{escape(message)}</p>")


def error_page(status: int, message: str, current: str | None = None) -> str:
    """A refusal; ``current``: the participant's own page, to go on from (a reload would
    send the refused form again)."""
    onward = (f'<p><a href="{escape(current)}">Go on to your current page</a></p>'
              if current else "")
    return document("A robot explains itself", f'<p class="error">{escape(message)}</p>'
                    f"{onward}<p>(HTTP {status})</p>")


def code_page(action: str) -> str:
    """Where a participant without a link types their code."""
    return document("A robot explains itself", f"""
<form method="get" action="{escape(action)}"><p><label>Your participant code:
<input name="code" autocomplete="off" required></label> <button type="submit">Start</button></p>
</form>""")


def login_page(action: str, message: str | None = None) -> str:
    """The admin page's login: a form for the study's token, sent in the body (an address
    would keep it in the browser's history); ``message``: why the last try was refused."""
    refused = f'<p class="error">{escape(message)}</p>' if message else ""
    return document("Study admin: log in", f"""{refused}
<form method="post" action="{escape(action)}"><p><label>The study's token (the file
<code>admin_token</code> in the study folder):
<input type="password" name="token" autocomplete="off" required></label>
<button type="submit">Log in</button></p></form>""")


def admin_page(study: Study, rows: Sequence[dict], counts: dict[str, dict[str, int]],
               base: str) -> str:
    """Progress of every participant, and how many answered each scenario per condition."""
    finished = sum(r["finished"] for r in rows)
    started = sum(r["answered"] > 0 for r in rows)

    def when(t: float | None) -> str:
        return "" if t is None else datetime.datetime.fromtimestamp(t).strftime("%Y-%m-%d %H:%M:%S")

    lines = "".join(
        f"<tr><td>{escape(r['participant'])}</td><td>{r['answered']} / {r['pages']}</td>"
        f"<td>{'finished' if r['finished'] else 'started' if r['answered'] else '—'}</td>"
        f"<td>{when(r['last_answer'])}</td><td><code>{escape(base)}/p/{escape(r['code'])}"
        "</code></td></tr>" for r in rows)
    body = (f"<p>{len(rows)} participants: {finished} finished, {started - finished} under "
            f"way, {len(rows) - started} not started. Export the answers with "
            f"<code>xar study export {escape(str(study.folder))}</code>.</p>"
            "<h2>Question 1 answered, by scenario and condition</h2><table><tr><th>scenario"
            "</th>" + "".join(f"<th>{escape(c)}</th>" for c in study.conditions) + "</tr>"
            + "".join(f"<tr><td>{escape(s)}</td>" + "".join(
                f"<td>{n}</td>" for n in by_condition.values()) + "</tr>"
                for s, by_condition in counts.items())
            + "</table><h2>Participants</h2><table><tr><th>participant</th>"
            "<th>pages answered</th><th>state</th>"
            f"<th>last answer</th><th>link</th></tr>{lines}</table>")
    return document(f"Study {study.name}: progress", body)
