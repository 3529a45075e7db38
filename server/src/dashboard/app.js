// Kestrel's dashboard: plain ES module, no build step, no third-party code. It polls U0's public
// REST API with the bearer token the page was opened with (#/...?token=..., kept in this tab's
// sessionStorage and removed from the address bar), so it shows nothing a client could not fetch.
// Views: missions (list), one mission (top-view map, UAVs with trails, task points by state, U0's
// queue and the tasks in flight), one task point's sphere unfolded as its m x n grid (eq 5-7) with a clicked cell's picture,
// jobs (list), one job (reward and loss curves growing, results as tables).

const SVG_NS = "http://www.w3.org/2000/svg";
/** How often a view polls, milliseconds. */
const POLL_MS = 1000;
/** Positions kept per UAV trail. */
const TRAIL = 80;
/** Refetch the elements (the largest answer) every this many polls. */
const ELEMENTS_EVERY = 3;

// ---- small DOM helpers (text goes in as text, never as HTML) ----

function h(tag, attrs = {}, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k === "on") for (const [ev, f] of Object.entries(v)) e.addEventListener(ev, f);
    else if (v !== undefined && v !== null) e.setAttribute(k, v);
  }
  for (const c of children.flat()) e.append(c instanceof Node ? c : document.createTextNode(String(c)));
  return e;
}

function s(tag, attrs = {}, ...children) {
  const e = document.createElementNS(SVG_NS, tag);
  for (const [k, v] of Object.entries(attrs)) if (v !== undefined && v !== null) e.setAttribute(k, v);
  for (const c of children.flat()) e.append(c instanceof Node ? c : document.createTextNode(String(c)));
  return e;
}

function table(head, rows) {
  return h("table", {}, h("thead", {}, h("tr", {}, head.map((c) => h("th", {}, c)))),
    h("tbody", {}, rows.map((r) => h("tr", {}, r.map((c) => (c instanceof Node ? h("td", {}, c) : h("td", { class: typeof c === "number" ? "num" : "" }, fmt(c))))))));
}

function fmt(v) {
  if (typeof v !== "number") return v ?? "";
  if (Number.isInteger(v)) return String(v);
  return Math.abs(v) >= 100 ? v.toFixed(1) : v.toFixed(3);
}

function setStatus(text, error = false) {
  const e = document.getElementById("status");
  e.textContent = text;
  e.className = error ? "error" : "";
}

// ---- the API ----

const TOKEN_KEY = "kestrel-token";

function takeTokenFromAddress() {
  const m = location.hash.match(/[?&]token=([^&]+)/);
  if (m) {
    let token = m[1];
    try { token = decodeURIComponent(token); } catch { /* kept as written */ }
    sessionStorage.setItem(TOKEN_KEY, token);
    history.replaceState(null, "", location.pathname + location.hash.replace(/[?&]token=[^&]+/, ""));
  }
}

class NeedToken extends Error {}

async function api(path) {
  const token = sessionStorage.getItem(TOKEN_KEY);
  if (!token) throw new NeedToken("no token");
  const r = await fetch(path, { headers: { Authorization: `Bearer ${token}`, Accept: "application/json" } });
  if (r.status === 401 || r.status === 403) throw new NeedToken(`U0 refused the token (${r.status})`);
  const body = await r.json().catch(() => null);
  if (!r.ok) throw new Error(body?.error?.message ?? `${r.status} ${r.statusText}`);
  return body;
}

/** A GET whose answer is a file (an element's picture), as a Blob; errors as `api` gives them. */
async function apiBlob(path) {
  const token = sessionStorage.getItem(TOKEN_KEY);
  if (!token) throw new NeedToken("no token");
  const r = await fetch(path, { headers: { Authorization: `Bearer ${token}` } });
  if (r.status === 401 || r.status === 403) throw new NeedToken(`U0 refused the token (${r.status})`);
  if (!r.ok) {
    const body = await r.json().catch(() => null);
    throw new Error(body?.error?.message ?? `${r.status} ${r.statusText}`);
  }
  return r.blob();
}

/** Counts finished polls on <body data-polls>, so tests and benches can wait for the next one. */
function polled() {
  document.body.dataset.polls = String(Number(document.body.dataset.polls ?? 0) + 1);
}

/** Runs `tick` now and then every POLL_MS until `alive()` is false; errors go to the status line. */
function poll(tick, alive) {
  const loop = async () => {
    if (!alive()) return;
    try {
      await tick();
      setStatus(`updated ${new Date().toLocaleTimeString()}`);
      polled();
    } catch (e) {
      if (!alive()) return;
      if (e instanceof NeedToken) return tokenForm(e.message);
      setStatus(e.message, true);
    }
    if (alive()) setTimeout(loop, POLL_MS);
  };
  loop();
}

function tokenForm(why) {
  const view = document.getElementById("view");
  const input = h("input", { name: "token", placeholder: "kst_...", autocomplete: "off" });
  view.replaceChildren(h("h2", {}, "A token to read U0 with"),
    h("p", { class: "muted" }, `${why}. Mint a viewer token with `, h("code", {}, "kestrel token create --role viewer --name dashboard"), "."),
    h("form", { class: "token", on: { submit: (ev) => { ev.preventDefault(); sessionStorage.setItem(TOKEN_KEY, input.value.trim()); route(); } } },
      input, " ", h("button", { type: "submit" }, "Open")));
}

// ---- colours ----

/** 0..1 to a white-to-blue ramp. */
function ramp(v) {
  const t = Math.max(0, Math.min(1, Number.isFinite(v) ? v : 0));
  const c = (a, b) => Math.round(a + (b - a) * t);
  return `rgb(${c(240, 31)},${c(244, 119)},${c(248, 180)})`;
}

const TASK_STATES = {
  unseen: ["#b0b7c3", "not yet imaged"],
  surveying: ["#1f77b4", "being surveyed"],
  suspect: ["#ff7f0e", "suspected defects, fine tasks open"],
  done: ["#2ca02c", "surveyed, no task open"],
};

function taskStates(spec, elements, tasks) {
  const per = spec.task_points.map(() => ({ inspected: 0, captured: 0, suspected: 0, open: 0 }));
  for (const e of elements) {
    const p = per[e.task];
    if (!p || e.class === "uninspected") continue;
    p.inspected += 1;
    if (e.captured) p.captured += 1;
    if (e.suspected) p.suspected += 1;
  }
  for (const t of tasks) if ((t.status === "queued" || t.status === "active") && per[t.task]) per[t.task].open += 1;
  return per.map((p) => ({ ...p, state: p.open > 0 ? "suspect" : p.captured === 0 ? "unseen" : p.captured < p.inspected ? "surveying" : "done" }));
}

// ---- views ----

function missionsView(view, alive) {
  const body = h("div");
  view.replaceChildren(h("h2", {}, "Missions"), body);
  poll(async () => {
    const { missions } = await api("/missions?limit=50");
    body.replaceChildren(missions.length === 0 ? h("p", { class: "muted" }, "No missions yet: kestrel mission submit, or POST /missions.") :
      table(["mission", "name", "status", "progress", "step", "detections", "policy", "created", "owner"],
        missions.map((m) => [h("a", { href: `#/missions/${m.id}` }, m.id.slice(0, 12)), m.name, m.status,
          h("progress", { max: m.horizon, value: m.step }), `${m.step}/${m.horizon}`, m.detections, m.policy, m.created_at, m.owner ?? "—"])));
  }, alive);
}

function missionView(view, alive, raw) {
  const id = encodeURIComponent(raw);
  const head = h("div"), map = h("div", { class: "panel" }), side = h("div"), metrics = h("div");
  view.replaceChildren(h("p", {}, h("a", { href: "#/" }, "← missions")), head, h("div", { class: "row" }, map, side), metrics);
  let spec = null, elements = [], n = 0;
  const trails = new Map();
  poll(async () => {
    if (!spec) spec = await api(`/missions/${id}/spec`);
    const [m, { uavs }, { tasks }] = await Promise.all([api(`/missions/${id}`), api(`/missions/${id}/uavs`), api(`/missions/${id}/tasks`)]);
    if (n++ % ELEMENTS_EVERY === 0 || m.status !== "running") elements = (await api(`/missions/${id}/elements`)).elements;
    for (const u of uavs) {
      const t = trails.get(u.uav) ?? [];
      const last = t[t.length - 1];
      if (!last || last[0] !== u.position[0] || last[1] !== u.position[1]) t.push(u.position);
      trails.set(u.uav, t.slice(-TRAIL));
    }
    head.replaceChildren(h("h2", {}, `${m.name} `, h("span", { class: "muted" }, `(${m.id})`)),
      h("p", {}, `${m.status} · step ${m.step}/${m.horizon} `, h("progress", { max: m.horizon, value: m.step }),
        ` · ${m.uavs} UAVs · ${m.task_points} task points · ${m.detections} detections · policy ${m.policy}${m.lockstep ? " · lockstep" : ""}`));
    const states = taskStates(spec, elements, tasks);
    map.replaceChildren(drawMap(spec, states, uavs, trails, id),
      h("div", { class: "legend" }, Object.entries(TASK_STATES).map(([k, [c, label]]) => h("span", {}, s("svg", { width: 12, height: 12, class: "swatch" }, s("circle", { cx: 6, cy: 6, r: 5, fill: c })), label)),
        h("span", {}, "● UAV (trail: its last positions)"), h("span", {}, "■ base U0")));
    const queued = tasks.filter((t) => t.status === "queued").sort((a, b) => b.priority - a.priority);
    const active = tasks.filter((t) => t.status === "active");
    const offers = active.filter((t) => t.offered_by !== null && t.offered_by !== undefined);
    const ended = tasks.filter((t) => t.status === "done" || t.status === "expired");
    side.replaceChildren(
      h("h3", {}, `U0's queue (${queued.length} fine tasks waiting, by priority)`),
      h("div", { class: "scroll" }, table(["task", "point", "element", "priority", "deadline"], queued.slice(0, 40).map((t) => [t.id, t.task, t.element, t.priority, t.deadline]))),
      h("h3", {}, `In flight (${active.length} fine tasks held by UAVs, ${offers.length} offered to neighbours)`),
      h("div", { class: "scroll" }, table(["task", "point", "element", "views done", "U_coop", "offered by", "deadline"],
        active.map((t) => [t.id, t.task, t.element, t.views_done, t.cooperators.map((u) => `U${u + 1}`).join(", "), t.offered_by === null || t.offered_by === undefined ? "—" : `U${t.offered_by + 1}`, t.deadline]))),
      h("p", { class: "muted" }, `${ended.filter((t) => t.status === "done").length} done, ${ended.filter((t) => t.status === "expired").length} expired · the mission report: kestrel mission report ${raw}`),
      h("h3", {}, "UAVs"),
      table(["UAV", "x", "y", "z", "energy", "assignment", "worker"], uavs.map((u) => [`U${u.uav + 1}`, u.position[0], u.position[1], u.position[2], u.energy, u.assignment, u.worker ?? "—"])));
    metrics.replaceChildren(h("h3", {}, m.status === "running" ? "Metrics so far" : "Metrics"),
      table(["metric", "value"], Object.entries(m.metrics ?? {}).filter(([, v]) => typeof v === "number" || typeof v === "boolean").map(([k, v]) => [k, typeof v === "boolean" ? String(v) : v])));
  }, alive);
}

function drawMap(spec, states, uavs, trails, id) {
  const [W, H] = [spec.space.size[0], spec.space.size[1]];
  const px = 620, scale = px / Math.max(W, H);
  const X = (x) => x * scale, Y = (y) => (H - y) * scale;
  const g = s("svg", { class: "map", width: W * scale, height: H * scale, viewBox: `0 0 ${W * scale} ${H * scale}`, "data-uavs": uavs.length, "data-tasks": spec.task_points.length });
  g.append(s("title", {}, "Top view: x east, y north (metres)"));
  spec.task_points.forEach((t, j) => {
    const st = states[j];
    const a = s("a", { href: `#/missions/${id}/tasks/${j}` },
      s("circle", { class: "task", cx: X(t.center[0]), cy: Y(t.center[1]), r: Math.max(4, t.radius * scale), fill: TASK_STATES[st.state][0], "fill-opacity": 0.8, stroke: "#333", "data-task": j, "data-state": st.state },
        s("title", {}, `task point ${j}: ${TASK_STATES[st.state][1]}; ${st.captured}/${st.inspected} elements imaged, ${st.suspected} suspected, ${st.open} fine tasks open`)));
    g.append(a);
  });
  g.append(s("rect", { x: X(spec.base[0]) - 5, y: Y(spec.base[1]) - 5, width: 10, height: 10, fill: "#000" }, s("title", {}, "base (U0)")));
  for (const u of uavs) {
    const t = trails.get(u.uav) ?? [];
    if (t.length > 1) g.append(s("polyline", { points: t.map((p) => `${X(p[0])},${Y(p[1])}`).join(" "), fill: "none", stroke: "#d62728", "stroke-opacity": 0.45, "stroke-width": 2 }));
    g.append(s("g", { class: "uav", "data-uav": u.uav, "data-x": u.position[0].toFixed(2), "data-y": u.position[1].toFixed(2) },
      s("circle", { cx: X(u.position[0]), cy: Y(u.position[1]), r: 5, fill: "#d62728", stroke: "#fff" }),
      s("text", { x: X(u.position[0]) + 7, y: Y(u.position[1]) - 6, "font-size": 11 }, `U${u.uav + 1}`),
      s("title", {}, `UAV ${u.uav + 1}: ${u.assignment}, energy ${fmt(u.energy)}, z ${fmt(u.position[2])} m`)));
  }
  return g;
}

const GRID_MODES = {
  weight: ["importance weight ω (eq 6)", (e) => ramp(e.weight)],
  captured: ["capture state c_{d,b} (eq 7)", (e) => (e.captured ? "#2ca02c" : "#e3e6eb")],
  c_coarse: ["c_coarse, highest screening confidence (eq 10)", (e) => ramp(e.c_coarse)],
  q_final: ["Q_final, delivered image quality (eq 12)", (e) => ramp(e.q_final)],
};

function sphereView(view, alive, raw, j) {
  const id = encodeURIComponent(raw);
  let mode = "weight";
  const select = h("select", { on: { change: (ev) => { mode = ev.target.value; draw(); } } },
    Object.entries(GRID_MODES).map(([k, [label]]) => h("option", { value: k }, label)));
  const grid = h("div", { class: "panel" }), dets = h("div");
  const picture = h("div", { class: "panel picture" }, h("p", { class: "muted" }, "Click a cell for its picture: its best fine view, or the survey image that screened it."));
  let shownUrl = null, clicks = 0;
  // The picture behind a cell, as U0 re-draws it: the best fine view if it has one, else its coarse image.
  const show = async (element) => {
    const click = ++clicks;
    const base = `/missions/${id}/elements/${j}/${element}/image`;
    picture.replaceChildren(h("p", { class: "muted" }, `element ${element}: drawing…`));
    // Asking only for what U0 has (a 404 would be a console error): the best fine view once one
    // is accepted, else the coarse image; the fine tasks are asked for on the click, not each poll.
    let blob = null, which = "coarse", why = "";
    try {
      const { tasks } = await api(`/missions/${id}/tasks`);
      if (tasks.some((t) => t.task === j && t.element === Number(element) && t.views_done > 0)) which = "best";
      blob = await apiBlob(`${base}?view=${which}`);
    } catch (e) { if (e instanceof NeedToken) return tokenForm(e.message); why = e.message; }
    // A later click's answer is the one to show, whichever comes back first.
    if (click !== clicks) return;
    if (shownUrl) URL.revokeObjectURL(shownUrl);
    shownUrl = null;
    if (!blob) return picture.replaceChildren(h("p", { class: "muted" }, `element ${element}: no picture (${why})`));
    shownUrl = URL.createObjectURL(blob);
    picture.replaceChildren(h("img", { class: "evidence", src: shownUrl, alt: `element ${element}, ${which} view`, "data-element": element, "data-view": which }),
      h("p", { class: "muted" }, `element ${element}: ${which === "best" ? "its best fine view" : "the survey image that screened it"}; green: the planted defect (simulation truth), red: U0's detector`));
  };
  view.replaceChildren(h("p", {}, h("a", { href: `#/missions/${id}` }, "← mission")), h("h2", {}, `Task point ${j}: its sphere unfolded`),
    h("p", {}, "Colour by ", select, h("span", { class: "muted" }, " · rows: elevation bands d (top row the top of the sphere), columns: azimuth sectors b from +x anticlockwise; grey: uninspected (faces the ground); dashed: a planted defect (simulation truth)")),
    h("div", { class: "row" }, grid, picture), h("h3", {}, "Detections on this task point"), dets);
  let spec = null, elements = [], detections = [], cursor = 0;
  const draw = () => {
    if (!spec) return;
    const t = spec.task_points[j];
    const [m, n, cell] = [t.bands, t.sectors, 34];
    const planted = new Set((t.defects ?? []).map((d) => d.element[0] * n + d.element[1]));
    const g = s("svg", { class: "grid", width: n * cell + 40, height: m * cell + 24, "data-cells": m * n, "data-bands": m, "data-sectors": n });
    for (const e of elements) {
      const d = Math.floor(e.element / n), b = e.element % n;
      const x = 36 + b * cell, y = (m - 1 - d) * cell;
      const fill = e.class === "uninspected" ? "#cfd3d9" : GRID_MODES[mode][1](e);
      g.append(s("rect", { class: "cell", x, y, width: cell, height: cell, fill, "data-element": e.element, "data-band": d, "data-sector": b, "data-screened": e.c_coarse > 0 ? 1 : 0 },
        s("title", {}, `element ${e.element} (band ${d}, sector ${b}), ${e.class}: ω ${fmt(e.weight)}, captured ${e.captured}, c_coarse ${fmt(e.c_coarse)}, Q_final ${fmt(e.q_final)}${e.suspected ? ", suspected" : ""}`)));
      if (planted.has(e.element)) g.append(s("rect", { class: "planted", x: x + 4, y: y + 4, width: cell - 8, height: cell - 8 }));
    }
    for (let d = 0; d < m; d++) g.append(s("text", { x: 2, y: (m - 1 - d) * cell + cell / 2 + 4, "font-size": 11 }, `d${d}`));
    for (let b = 0; b < n; b++) g.append(s("text", { x: 36 + b * cell + 8, y: m * cell + 16, "font-size": 11 }, `b${b}`));
    g.addEventListener("click", (ev) => { const el = ev.target.closest("rect.cell"); if (el) show(el.dataset.element); });
    grid.replaceChildren(g, h("p", { class: "muted" }, `${m} × ${n} = ${m * n} elements; scale 0 (light) to 1 (dark blue) for the continuous modes`));
  };
  poll(async () => {
    if (!spec) spec = await api(`/missions/${id}/spec`);
    if (!spec.task_points[j]) throw new Error(`the mission has no task point ${j}`);
    elements = (await api(`/missions/${id}/elements`)).elements.filter((e) => e.task === j);
    for (;;) {
      const page = await api(`/missions/${id}/detections?task=${j}&cursor=${cursor}&limit=1000`);
      detections.push(...page.detections);
      cursor = page.detections.length ? page.detections[page.detections.length - 1].id : cursor;
      if (page.next_cursor === undefined) break;
    }
    draw();
    const names = ["crack", "corrosion", "loosening", "deformation"];
    const latest = detections.slice(-200).reverse();
    dets.replaceChildren(h("p", { class: "muted" }, `${detections.length} detections, newest first (last 200)`),
      h("div", { class: "scroll" }, table(["step", "UAV", "element", "quality", "top class", "c_coarse"],
        latest.map((d) => { const k = d.scores.indexOf(Math.max(...d.scores)); return [d.step, d.uav + 1, d.element, d.quality, `${names[k]} ${fmt(d.scores[k])}`, d.c_coarse]; }))));
  }, alive);
}

function jobsView(view, alive) {
  const body = h("div");
  view.replaceChildren(h("h2", {}, "Jobs"), body);
  poll(async () => {
    const { jobs } = await api("/jobs?limit=50");
    body.replaceChildren(jobs.length === 0 ? h("p", { class: "muted" }, "No jobs yet: kestrel job submit, or POST /jobs.") :
      table(["job", "kind", "status", "worker", "error", "owner"], jobs.map((j) => [h("a", { href: `#/jobs/${j.id}` }, j.id.slice(0, 12)), j.kind, j.status, j.worker_id ?? "—", j.error ?? "", j.owner ?? "—"])));
  }, alive);
}

const CURVES = [["charts/episodic_return", "episode reward (team sum)"], ["losses/actor_loss", "actor loss"], ["losses/critic_loss", "critic loss"]];

function chart(name, label, points) {
  const [W, H, L, B] = [440, 220, 56, 28];
  const g = s("svg", { class: "chart", width: W, height: H, "data-metric": name, "data-points": points.length });
  g.append(s("text", { x: L, y: 14, "font-size": 12 }, label));
  if (points.length === 0) return g;
  const xs = points.map((p) => p[0]), ys = points.map((p) => p[1]);
  const [x0, x1] = [Math.min(...xs), Math.max(...xs, Math.min(...xs) + 1)];
  let [y0, y1] = [Math.min(...ys), Math.max(...ys)];
  if (y1 - y0 < 1e-9) { y0 -= 1; y1 += 1; }
  const X = (x) => L + ((x - x0) / (x1 - x0)) * (W - L - 10), Y = (y) => 22 + (1 - (y - y0) / (y1 - y0)) * (H - 22 - B);
  g.append(s("line", { x1: L, y1: H - B, x2: W - 10, y2: H - B, stroke: "#999" }), s("line", { x1: L, y1: 22, x2: L, y2: H - B, stroke: "#999" }));
  g.append(s("text", { x: 2, y: 26, "font-size": 10 }, fmt(y1)), s("text", { x: 2, y: H - B, "font-size": 10 }, fmt(y0)));
  g.append(s("text", { x: L, y: H - 8, "font-size": 10 }, `episode ${x0}`), s("text", { x: W - 90, y: H - 8, "font-size": 10 }, `episode ${x1}`));
  g.append(s("polyline", { points: points.map((p) => `${X(p[0]).toFixed(1)},${Y(p[1]).toFixed(1)}`).join(" "), fill: "none", stroke: "#1f77b4", "stroke-width": 1.5 }));
  return g;
}

function jobView(view, alive, raw) {
  const id = encodeURIComponent(raw);
  const head = h("div"), charts = h("div", { class: "row" }), results = h("div");
  view.replaceChildren(h("p", {}, h("a", { href: "#/jobs" }, "← jobs")), head, charts, results);
  const series = new Map();
  let after = -1;
  poll(async () => {
    const job = await api(`/jobs/${id}`);
    const { metrics } = await api(`/jobs/${id}/metrics?after=${after}`);
    for (const m of metrics) {
      if (!series.has(m.name)) series.set(m.name, []);
      series.get(m.name).push([m.step, m.value]);
      after = Math.max(after, m.step);
    }
    const last = [...series.values()].reduce((k, v) => Math.max(k, v.length ? v[v.length - 1][0] : 0), 0);
    head.replaceChildren(h("h2", {}, `${job.kind} job `, h("span", { class: "muted" }, `(${job.id})`)),
      h("p", {}, `${job.status}${job.worker_id ? ` on ${job.worker_id}` : ""} · ${last} episodes reported${job.error ? ` · ${job.error}` : ""}`),
      h("p", { class: "muted" }, `spec: ${JSON.stringify(job.spec)}`));
    const shown = job.kind === "train" ? CURVES : [...series.keys()].slice(0, 6).map((k) => [k, k]);
    charts.replaceChildren(...shown.map(([name, label]) => chart(name, label, series.get(name) ?? [])));
    results.replaceChildren(...resultTables(job.result));
  }, alive);
}

/** An eval job's summary or a report job's cells as tables. */
function resultTables(result) {
  if (!result) return [];
  if (Array.isArray(result.summary)) {
    return [h("h3", {}, `${result.method} on ${result.scenario}: mean and 95% interval over ${result.seeds?.length ?? "?"} episodes`),
      table(["metric", "mean", "± 95%", "min", "max"], result.summary.map((m) => [m.metric, m.mean, m.ci95, m.min, m.max]))];
  }
  if (Array.isArray(result.cells)) {
    const metrics = [...new Set(result.cells.flatMap((c) => Object.keys(c.stats ?? {})))];
    return [h("h3", {}, "Report: mean ± 95% interval per scale and method"),
      table(["scale", "method", ...metrics], result.cells.map((c) => [c.scenario, c.method, ...metrics.map((k) => (c.stats?.[k] ? `${fmt(c.stats[k].mean)} ± ${fmt(c.stats[k].ci95)}` : c.missing ?? "n/a"))]))];
  }
  return [h("pre", {}, JSON.stringify(result, null, 2))];
}

// ---- routing ----

let generation = 0;

function route() {
  takeTokenFromAddress();
  const mine = ++generation;
  const alive = () => mine === generation;
  const view = document.getElementById("view");
  const path = location.hash.replace(/^#/, "").split("?")[0] || "/";
  let m;
  if ((m = path.match(/^\/missions\/([A-Za-z0-9_-]+)\/tasks\/(\d+)$/))) sphereView(view, alive, m[1], Number(m[2]));
  else if ((m = path.match(/^\/missions\/([A-Za-z0-9_-]+)$/))) missionView(view, alive, m[1]);
  else if ((m = path.match(/^\/jobs\/([A-Za-z0-9_-]+)$/))) jobView(view, alive, m[1]);
  else if (path === "/jobs") jobsView(view, alive);
  else missionsView(view, alive);
}

window.addEventListener("hashchange", route);
route();
