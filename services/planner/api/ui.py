"""The dashboard: a small web page over the job API, at /ui (and / redirects there).

No frontend build: HTML files and one script served from the package (`static/`). The
jobs page is rendered with the service's problem sets and planners filled in; everything
about jobs comes from the JSON API through the page's script, which sends the bearer
token when the service has one. So the pages and their assets hold no job data and load
without the token (`OPEN_PREFIXES`); the script asks for the token on the first 401 and
keeps it in the browser's localStorage.
"""

from __future__ import annotations

import html
from importlib.resources import files
from pathlib import Path
from string import Template

from fastapi import FastAPI
from fastapi.responses import FileResponse, HTMLResponse, RedirectResponse
from fastapi.staticfiles import StaticFiles

from shared.schemas.outcome import PlannerName

STATIC = Path(str(files("services.planner.api") / "static"))
OPEN_PATHS = frozenset({"/"})
OPEN_PREFIXES = ("/ui",)


def _options(values: list[str], selected: str) -> str:
    return "".join(
        f'<option value="{html.escape(v)}"{" selected" if v == selected else ""}>'
        f"{html.escape(v)}</option>"
        for v in values
    )


def jobs_page() -> str:
    from services.planner.problems import PROBLEM_SETS

    page = Template((STATIC / "index.html").read_text())
    return page.substitute(
        problem_set_options=_options(list(PROBLEM_SETS), "table-to-fridge"),
        planner_options=_options([p.value for p in PlannerName], PlannerName.BASELINE.value),
    )


def add_dashboard(app: FastAPI) -> None:
    """Serve the dashboard's pages and static files on `app`."""
    page = jobs_page()

    @app.get("/", include_in_schema=False)
    def root() -> RedirectResponse:
        return RedirectResponse("/ui")

    @app.get("/ui", include_in_schema=False)
    def jobs() -> HTMLResponse:
        return HTMLResponse(page)

    @app.get("/ui/jobs/{job_id}", include_in_schema=False)
    def job(job_id: str) -> FileResponse:
        return FileResponse(STATIC / "job.html", media_type="text/html")

    app.mount("/ui/static", StaticFiles(directory=STATIC), name="ui-static")
