// The planner dashboard: the jobs page (/ui) and a job's page (/ui/jobs/{id}).
// Everything it shows comes from the JSON API; with PIGI_API_TOKEN set the API wants
// "Authorization: Bearer <token>", which this page asks for once (on the first 401) and
// keeps in localStorage. The replay GIF is fetched with that header and shown as a blob.
"use strict";

const TOKEN_KEY = "pigi.token";
const ACTIVE = new Set(["queued", "started", "deferred", "scheduled"]);
const FAST = 1500; // ms between refreshes while a job runs or waits
const SLOW = 10000;

class NeedToken extends Error {}

function token() {
  return localStorage.getItem(TOKEN_KEY) || "";
}

function headers(extra = {}) {
  const t = token();
  return t ? { ...extra, Authorization: `Bearer ${t}` } : extra;
}

// One line from an error body: FastAPI's validation list ("options.k: ...") or a detail.
function detail(body, status) {
  const d = body && body.detail;
  if (Array.isArray(d) && d.length) {
    return d
      .map((e) => `${(e.loc || []).slice(1).join(".") || "(body)"}: ${e.msg}`)
      .join("; ");
  }
  return d ? String(d) : `HTTP ${status}`;
}

async function api(path, options = {}) {
  const response = await fetch(path, { ...options, headers: headers(options.headers) });
  if (response.status === 401) {
    askForToken(response);
    throw new NeedToken("this service needs its API token");
  }
  return response;
}

async function json(path, options) {
  const response = await api(path, options);
  let body = null;
  try {
    body = await response.json();
  } catch (_) {
    body = null;
  }
  if (!response.ok) {
    const error = new Error(detail(body, response.status));
    error.status = response.status;
    throw error;
  }
  return body;
}

function askForToken() {
  const form = document.getElementById("token-form");
  if (!form.hidden) return;
  if (token()) localStorage.removeItem(TOKEN_KEY); // the one kept was refused
  form.hidden = false;
  document.getElementById("token").focus();
}

function setUpToken(refresh) {
  const form = document.getElementById("token-form");
  form.addEventListener("submit", (event) => {
    event.preventDefault();
    localStorage.setItem(TOKEN_KEY, document.getElementById("token").value.trim());
    form.hidden = true;
    refresh();
  });
}

// --- small DOM helpers (text only: nothing from the API is parsed as HTML) ---------

function el(tag, attrs = {}, ...children) {
  const node = document.createElement(tag);
  for (const [key, value] of Object.entries(attrs)) {
    if (value === undefined || value === null) continue;
    if (key === "className") node.className = value;
    else node.setAttribute(key, value);
  }
  for (const child of children) {
    if (child === undefined || child === null) continue;
    node.append(child instanceof Node ? child : String(child));
  }
  return node;
}

function fixed(value, digits = 2) {
  return value === undefined || value === null ? "" : Number(value).toFixed(digits);
}

function when(iso) {
  return iso ? new Date(iso).toLocaleTimeString() : "";
}

function problemOf(job) {
  const r = job.request;
  if (!r) return "";
  if (r.problem) return `${r.problem.problem_set} seed ${r.problem.seed} (inline)`;
  return `${r.problem_set} seed ${r.seed}`;
}

function outcomeOf(job) {
  if (job.result) {
    const r = job.result;
    const plan = r.success ? `solved: ${r.plan}` : "not solved";
    return `${plan} (${r.attempts} plans, ${fixed(r.total_seconds, 1)} s)`;
  }
  if (job.error) return job.error;
  if (job.cancel_requested) return "cancel requested";
  return "";
}

async function showQueue() {
  const q = await json("/v1/queue");
  const silent = q.workers_silent ? `, ${q.workers_silent} silent` : "";
  document.getElementById("queue").textContent =
    `queue ${q.queue}: ${q.queued} queued, ${q.started} running, ${q.finished} finished, ` +
    `${q.failed} failed, ${q.canceled} canceled · workers: ${q.workers} live (${q.workers_busy} busy${silent})`;
  return q;
}

function schedule(refresh, active) {
  clearTimeout(schedule.timer);
  schedule.timer = setTimeout(refresh, active ? FAST : SLOW);
}

// Jobs this page submitted, until seen ended: a job a worker is just taking is briefly on
// neither rq's queue nor its started registry, so the list may miss it; keep refreshing.
const submitted = new Map(); // id -> when submitted (ms)
const WATCH = 60000;

function watching(jobs) {
  const now = Date.now();
  for (const job of jobs) {
    if (!ACTIVE.has(job.state)) submitted.delete(job.id);
  }
  for (const [id, at] of submitted) {
    if (now - at > WATCH) submitted.delete(id);
  }
  return submitted.size > 0;
}

// Refreshes may overlap (a timer's and a submit's): only the latest one started shows
// what it read, so an older answer never overwrites a newer one.
let latest = 0;

// --- the jobs page ------------------------------------------------------------------

function jobRow(job) {
  const p = job.progress || {};
  const progress = p.stage === "planning" ? `${p.attempts_done}/${p.attempts_started} plans` : p.stage;
  const link = el("a", { href: `/ui/jobs/${encodeURIComponent(job.id)}` }, job.id.slice(0, 8));
  return el(
    "tr",
    { "data-id": job.id, "data-state": job.state },
    el("td", {}, link),
    el("td", { className: `state ${job.state}` }, job.state),
    el("td", {}, job.request ? job.request.planner : ""),
    el("td", {}, problemOf(job)),
    el("td", {}, when(job.enqueued_at)),
    el("td", {}, job.queue_seconds === null ? "" : `${fixed(job.queue_seconds, 2)} s`),
    el("td", {}, progress || ""),
    el("td", { className: "plan" }, p.current_plan || ""),
    el("td", {}, fixed(p.current_score)),
    el("td", { className: "outcome" }, outcomeOf(job)),
  );
}

async function refreshJobs() {
  const mine = ++latest;
  const message = document.getElementById("jobs-message");
  let active = false;
  try {
    await showQueue();
    const { jobs } = await json("/v1/jobs");
    if (mine !== latest) return;
    document.querySelector("#jobs tbody").replaceChildren(...jobs.map(jobRow));
    active = watching(jobs) || jobs.some((j) => ACTIVE.has(j.state));
    message.textContent = jobs.length ? "" : "no jobs yet";
    document.getElementById("refreshed").textContent = `updated ${new Date().toLocaleTimeString()}`;
  } catch (error) {
    message.textContent = error.message;
    if (error instanceof NeedToken) return;
  }
  schedule(refreshJobs, active);
}

function requestFromForm(form) {
  const data = new FormData(form);
  const request = {
    problem_set: data.get("problem_set"),
    seed: Number(data.get("seed")),
    planner: data.get("planner"),
    options: {},
  };
  for (const name of ["k", "max_seconds", "plan_seconds", "plan_attempts", "refine_seed"]) {
    if (data.get(name) !== "") request.options[name] = Number(data.get(name));
  }
  if (data.get("precheck") !== "") request.options.precheck = data.get("precheck") === "true";
  return request;
}

function setUpSubmit() {
  const form = document.getElementById("submit-form");
  const message = document.getElementById("submit-message");
  form.addEventListener("submit", async (event) => {
    event.preventDefault();
    message.className = "message";
    message.textContent = "submitting…";
    try {
      const accepted = await json("/v1/jobs", {
        method: "POST",
        headers: { "Content-Type": "application/json" },
        body: JSON.stringify(requestFromForm(form)),
      });
      submitted.set(accepted.id, Date.now());
      message.replaceChildren(
        "queued job ",
        el("a", { href: `/ui/jobs/${encodeURIComponent(accepted.id)}` }, accepted.id),
      );
      refreshJobs();
    } catch (error) {
      message.className = "message error";
      message.textContent = error.message;
    }
  });
}

// --- a job's page -------------------------------------------------------------------

function attemptRow(attempt, i) {
  return el(
    "tr",
    { "data-status": attempt.status },
    el("td", {}, i + 1),
    el("td", { className: "plan" }, attempt.plan),
    el("td", {}, fixed(attempt.score)),
    el("td", { className: `outcome ${attempt.status}` }, attempt.reason || attempt.status),
    el("td", {}, attempt.failed_text || ""),
    el("td", {}, attempt.sampler || ""),
    el("td", {}, (attempt.colliding || []).join(", ")),
    el("td", {}, fixed(attempt.seconds)),
  );
}

function summaryOf(job) {
  const p = job.progress || {};
  const rows = [
    ["planner", job.request ? job.request.planner : ""],
    ["problem", problemOf(job)],
    ["queued at", when(job.enqueued_at)],
    ["started at", when(job.started_at)],
    ["ended at", when(job.ended_at)],
    ["waited", job.queue_seconds === null ? "" : `${fixed(job.queue_seconds, 2)} s`],
    ["attempt", `${job.attempt} (${job.retries_left} retries left)`],
    ["stage", p.stage],
    ["current plan", p.current_plan],
    ["current score", fixed(p.current_score)],
    ["worker", p.worker],
    ["outcome", outcomeOf(job)],
  ];
  for (const failed of job.failed_attempts || []) {
    rows.push([`attempt ${failed.attempt} failed`, failed.reason]);
  }
  return rows
    .filter(([, value]) => value !== undefined && value !== null && value !== "")
    .flatMap(([name, value]) => [el("dt", {}, name), el("dd", {}, value)]);
}

async function showReplay(id) {
  const figure = document.getElementById("replay-figure");
  const caption = document.getElementById("replay-caption");
  if (figure.dataset.loaded) return;
  figure.dataset.loaded = "loading";
  figure.hidden = false;
  caption.textContent = "drawing the replay…";
  try {
    const response = await api(`/v1/jobs/${encodeURIComponent(id)}/replay.gif`);
    if (!response.ok) {
      let body = null;
      try {
        body = await response.json();
      } catch (_) {
        body = null;
      }
      throw new Error(detail(body, response.status));
    }
    const img = document.getElementById("replay");
    img.src = URL.createObjectURL(await response.blob());
    const cached = response.headers.get("x-replay-cache") === "hit" ? " (cached)" : "";
    caption.textContent = `replay of the solution${cached}`;
  } catch (error) {
    caption.textContent = `no replay: ${error.message}`;
  }
}

function setUpSolutionLink(id) {
  const link = document.getElementById("solution-link");
  const path = `/v1/jobs/${encodeURIComponent(id)}/solution`;
  link.href = path;
  link.addEventListener("click", async (event) => {
    if (!token()) return; // a plain link works without a token
    event.preventDefault();
    const response = await api(path);
    const blob = new Blob([await response.text()], { type: "application/json" });
    window.open(URL.createObjectURL(blob), "_blank");
  });
}

async function refreshJob(id) {
  const mine = ++latest;
  const message = document.getElementById("job-message");
  let active = true;
  try {
    await showQueue();
    const job = await json(`/v1/jobs/${encodeURIComponent(id)}`);
    if (mine !== latest) return;
    active = ACTIVE.has(job.state);
    const state = document.getElementById("state");
    state.textContent = job.state;
    state.className = `state ${job.state}`;
    document.body.dataset.state = job.state;
    document.getElementById("summary").replaceChildren(...summaryOf(job));
    const attempts = job.result
      ? job.result.solution.statistics.attempts
      : job.progress.last_attempt
        ? [job.progress.last_attempt]
        : [];
    document.querySelector("#attempts tbody").replaceChildren(...attempts.map(attemptRow));
    if (job.result) {
      document.getElementById("solution-link").hidden = false;
      if (job.result.success) showReplay(id);
    }
    message.textContent = "";
  } catch (error) {
    message.textContent = error.message;
    if (error instanceof NeedToken) return;
    if (error.status === 404) return; // gone: nothing more will come
  }
  if (active) schedule(() => refreshJob(id), true);
}

// --- start ------------------------------------------------------------------------------

document.addEventListener("DOMContentLoaded", () => {
  if (document.body.dataset.page === "job") {
    const id = decodeURIComponent(location.pathname.split("/").pop());
    document.getElementById("job-id").textContent = id;
    document.title = `pigi job ${id}`;
    setUpSolutionLink(id);
    setUpToken(() => refreshJob(id));
    refreshJob(id);
  } else {
    setUpToken(refreshJobs);
    setUpSubmit();
    refreshJobs();
  }
});
