// The EMMA station page: tables with their maps, training jobs with live progress.
// Plain JavaScript against the REST API under /api/v1; no build step.
"use strict";

const API = "/api/v1";
const FINISHED = new Set(["succeeded", "failed", "cancelled", "interrupted"]);
const streams = new Map(); // job id -> EventSource

// The session cookie of the sign-in goes with every request (same origin).
async function api(method, path, body) {
  const options = { method, headers: { Accept: "application/json" } };
  if (body !== undefined) {
    options.headers["Content-Type"] = "application/json";
    options.body = JSON.stringify(body);
  }
  const response = await fetch(API + path, options);
  if (response.status === 401) {
    window.location.assign("/login?next=/station");  // the sign-in has expired
  }
  const text = await response.text();
  const data = text ? JSON.parse(text) : null;
  if (!response.ok) {
    // Problem details (RFC 9457): say what was wrong.
    const detail = data && (data.detail || data.title);
    throw new Error(detail || `${method} ${path}: HTTP ${response.status}`);
  }
  return data;
}

function element(tag, attributes = {}, ...children) {
  const node = document.createElement(tag);
  for (const [key, value] of Object.entries(attributes)) {
    if (key === "class") node.className = value;
    else if (key.startsWith("on")) node.addEventListener(key.slice(2), value);
    else node.setAttribute(key, value);
  }
  for (const child of children) node.append(child);
  return node;
}

function figure(value, digits = 3) {
  return typeof value === "number" ? value.toFixed(digits) : "–";
}

// ------------------------------------------------------------------ health

async function loadHealth() {
  const line = document.getElementById("status-line");
  try {
    const health = await api("GET", "/health");
    line.textContent = `Active table: ${health.active_table} · controller ` +
      `${health.controller_running ? "running" : "not running"} · ` +
      `${health.jobs_running} job(s) training`;
    const me = await api("GET", "/me");
    document.getElementById("who").textContent = `Signed in as ${me.user} (${me.role})`;
  } catch (error) {
    line.textContent = `Station unreachable: ${error.message}`;
  }
}

// ------------------------------------------------------------------ tables

async function loadTables() {
  const box = document.getElementById("tables");
  let tables;
  try {
    tables = await api("GET", "/tables");
  } catch (error) {
    box.replaceChildren(element("p", { class: "error" }, error.message));
    return;
  }
  box.replaceChildren(...tables.map(tableCard));
}

function tableCard(table) {
  const title = element("h3", {}, table.name,
    element("span", { class: "badge" }, table.source));
  if (table.active) title.append(element("span", { class: "badge active" }, "active"));
  const card = element("article", {
    class: "card", id: `table-${table.name}`, "data-table": table.name,
  }, title);
  if (table.error) {
    card.append(element("p", { class: "error" }, table.error));
    return card;
  }
  const s = table.stats || {};
  card.append(element("p", { class: "figures" },
    `${s.n_reached ?? "?"} of ${s.n_inside ?? "?"} nodes reached · TCP error max ` +
    `${figure(s.tcp_error_max_in)} in, median ${figure(s.tcp_error_median_in)} in · ` +
    `mean neighbour step ${figure(s.neighbour_step_mean_deg, 2)}°`));
  if (!table.active) {
    const message = element("span", { class: "error" });
    card.append(element("button", {
      type: "button",
      onclick: async () => {
        try {
          await api("PUT", "/controller/table", { name: table.name });
          await Promise.all([loadTables(), loadHealth()]);
        } catch (error) {
          message.textContent = ` ${error.message}`;
        }
      },
    }, "Activate"), message);
  }
  card.append(element("img", {
    src: `${table.plot_url}?v=${encodeURIComponent(JSON.stringify(s.n_reached))}`,
    alt: `Maps of table ${table.name}: TCP error, neighbour penalty and reachability`,
    loading: "lazy",
  }));
  return card;
}

// ------------------------------------------------------------------ jobs

function jobRow(job) {
  let row = document.querySelector(`tr[data-job-id="${job.id}"]`);
  if (!row) {
    row = element("tr", { "data-job-id": job.id },
      element("td", { class: "job-name" }), element("td", { class: "job-status" }),
      element("td", { class: "job-progress" }), element("td", { class: "job-created" }),
      element("td", { class: "job-actions" }));
    document.querySelector("#jobs tbody").prepend(row);
  }
  return row;
}

function progressText(job) {
  const p = job.progress || {};
  const parts = [];
  if (job.fraction !== null && job.fraction !== undefined) {
    parts.push(`${Math.round(job.fraction * 100)} %`);
  }
  if (p.nodes_reached !== undefined && p.nodes_total !== undefined) {
    parts.push(`${p.nodes_reached}/${p.nodes_total} nodes reached`);
  }
  if (p.phase) parts.push(`phase ${p.phase}`);
  if (p.pass_number !== undefined) parts.push(`pass ${p.pass_number}`);
  return parts.join(" · ");
}

function showJob(job) {
  const row = jobRow(job);
  row.dataset.status = job.status;
  row.querySelector(".job-name").textContent = job.name;
  const status = row.querySelector(".job-status");
  status.textContent = job.status + (job.error ? `: ${job.error}` : "");
  status.className = `job-status status-${job.status}`;
  const bar = element("progress", { max: "1" });
  if (job.fraction !== null && job.fraction !== undefined) bar.value = job.fraction;
  row.querySelector(".job-progress").replaceChildren(
    bar, " ", element("span", { class: "job-progress-text" }, progressText(job)));
  row.querySelector(".job-created").textContent = new Date(job.created_at).toLocaleString();
  const actions = row.querySelector(".job-actions");
  if (FINISHED.has(job.status)) {
    actions.replaceChildren(
      job.links.table ? element("a", { href: `#table-${job.table}` }, "table") : "");
  } else if (!actions.querySelector("button")) {
    actions.replaceChildren(element("button", {
      type: "button",
      onclick: async () => {
        try {
          showJob(await api("POST", `/training-jobs/${job.id}/cancel`));
        } catch (error) {
          status.textContent = `${job.status}: ${error.message}`;
        }
      },
    }, "Cancel"));
  }
}

function follow(job) {
  if (FINISHED.has(job.status) || streams.has(job.id)) return;
  const source = new EventSource(job.links.events);
  streams.set(job.id, source);
  const onEvent = (event) => {
    const update = JSON.parse(event.data);
    showJob(update);
    if (FINISHED.has(update.status)) {
      // The server ends the stream after the last status; do not let the browser reconnect.
      source.close();
      streams.delete(job.id);
      if (update.status === "succeeded") loadTables();
      loadHealth();
    }
  };
  source.addEventListener("status", onEvent);
  source.addEventListener("progress", onEvent);
  source.onerror = () => {
    // Reconnects by itself; if the job has finished meanwhile, the first event says so.
  };
}

async function loadJobs() {
  try {
    const { jobs } = await api("GET", "/training-jobs?limit=50");
    for (const job of jobs.slice().reverse()) {
      showJob(job);
      follow(job);
    }
  } catch (error) {
    document.getElementById("form-message").textContent = error.message;
  }
}

async function submitJob(event) {
  event.preventDefault();
  const form = event.target;
  const message = document.getElementById("form-message");
  message.className = "";
  const data = new FormData(form);
  let settings = {};
  const text = String(data.get("settings") || "").trim();
  try {
    if (text) settings = JSON.parse(text);
  } catch (error) {
    message.className = "error";
    message.textContent = `Trainer settings are not valid JSON: ${error.message}`;
    return;
  }
  const body = {
    name: String(data.get("name")),
    grid: {
      kind: "plane",
      x_range_ft: [Number(data.get("x0")), Number(data.get("x1"))],
      z_range_ft: [Number(data.get("z0")), Number(data.get("z1"))],
      spacing_ft: Number(data.get("spacing")),
    },
    profile: String(data.get("profile")),
    seed: Number(data.get("seed")),
    settings,
  };
  try {
    const job = await api("POST", "/training-jobs", body);
    message.textContent = `Job ${job.name} submitted (${job.status}); its progress is below.`;
    showJob(job);
    follow(job);
  } catch (error) {
    message.className = "error";
    message.textContent = error.message;
  }
}

document.getElementById("job-form").addEventListener("submit", submitJob);
loadHealth();
loadTables();
loadJobs();
