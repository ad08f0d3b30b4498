// harecap view: a static viewer of run directories. No network: data arrives as scripts that
// call harecap.put(name, data), which also works for pages opened from a file.
"use strict";

const harecap = (() => {
  const store = {};
  const waiting = {};
  let index = null;

  function put(name, data) {
    store[name] = data;
    if (name === "index") {
      index = data;
      start();
    }
    (waiting[name] || []).forEach((w) => w.resolve(data));
    delete waiting[name];
  }

  function load(name) {
    if (name in store) return Promise.resolve(store[name]);
    return new Promise((resolve, reject) => {
      const first = !(name in waiting);
      (waiting[name] = waiting[name] || []).push({ resolve, reject });
      if (!first) return;
      const tag = document.createElement("script");
      tag.src = "data/" + name.split("/").map(encodeURIComponent).join("/") + ".js";
      tag.onerror = () => {
        (waiting[name] || []).forEach((w) => w.reject(new Error("cannot load " + tag.src)));
        delete waiting[name];
        tag.remove();
      };
      document.head.appendChild(tag);
    });
  }

  function fail(message) {
    document.getElementById("main").innerHTML = `<p class="problem">${esc(message)}</p>`;
  }

  // ---- helpers -------------------------------------------------------------------------
  function esc(value) {
    return String(value ?? "").replace(/[&<>"']/g, (c) => ({
      "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;", "'": "&#39;",
    })[c]);
  }
  const FORMAT = new Intl.NumberFormat("en-US");
  const num = (n) => (n === null || n === undefined ? "n/a" : FORMAT.format(n));
  const pct = (a, b) => (b ? (100 * a / b).toFixed(1) + "%" : "n/a");
  const runById = (id) => index.runs.find((r) => r.id === id);
  const runLabel = (id) => { const r = runById(id); return r ? r.label : id; };
  const epLink = (key, text) => `<a href="#episode/${esc(key)}">${esc(text)}</a>`;

  function endBadge(row) {
    const t = row.termination;
    const cls = row.success ? "ok" : t === "unfinished" ? "warn" : t === "error" || t === "unreadable" ? "bad" : "fail";
    const title = row.problem ? ` title="${esc(row.problem)}"` : "";
    return `<span class="badge ${cls}"${title}>${esc(t)}</span>`;
  }
  const okBadge = (ok) => `<span class="badge ${ok ? "ok" : "fail"}">${ok ? "yes" : "no"}</span>`;

  function sourceBadge(g) {
    if (!g) return "";
    if (g.source === "rule") {
      const score = g.score === null || g.score === undefined ? "" : ` score ${Number(g.score).toFixed(2)}`;
      return `<span class="badge src-rule">rule ${esc(g.rule_id)}${score}</span>`;
    }
    if (g.source === "model") {
      const call = g.call_id === null || g.call_id === undefined ? "" : ` call #${g.call_id}`;
      return `<span class="badge src-model">model${call}</span>`;
    }
    if (g.source === "exact_shortcut") return `<span class="badge src-exact">exact shortcut</span>`;
    if (g.source === "none") return `<span class="badge src-none">no action</span>`;
    return `<span class="badge src-other">${esc(g.source)}</span>`;
  }

  // A plan reflex: the node's subtasks came from a learned decomposition, not a DOWN call.
  function planBadge(p) {
    if (!p) return "";
    const support = p.support === null || p.support === undefined ? "" : ` support ${p.support}`;
    return `<span class="badge src-plan" title="subtasks reused: ${esc(p.subtasks.join("; "))}">plan reflex ${esc(p.rule_id || p.planner)}${support}</span>`;
  }

  function setNav(name) {
    document.querySelectorAll("[data-nav]").forEach((a) => a.classList.toggle("active", a.dataset.nav === name));
  }

  function params(query) {
    const out = {};
    new URLSearchParams(query || "").forEach((v, k) => { out[k] = v; });
    return out;
  }

  // ---- routing -------------------------------------------------------------------------
  function start() {
    if (index.report) {
      const link = document.getElementById("report-link");
      link.href = index.report;
      link.hidden = false;
    }
    document.getElementById("sim-flag").hidden = !index.runs.some((r) => r.simulated);
    window.addEventListener("hashchange", route);
    route();
  }

  function route() {
    const [raw, query] = (location.hash.slice(1) || "runs").split("?");
    let path = raw;
    try { path = decodeURIComponent(raw); } catch { /* a malformed address: use it as it is */ }
    const [page, ...rest] = path.split("/");
    const arg = rest.join("/");
    const main = document.getElementById("main");
    window.scrollTo(0, 0);
    setNav(page === "episode" ? "episodes" : page === "pair" ? "pairs" : page);
    const pages = { runs: showRuns, episodes: showEpisodes, episode: showEpisode, pairs: showPairs, pair: showPair, library: showLibrary, file: showFile };
    (pages[page] || showRuns)(main, arg, params(query));
  }

  // The report links to episodes by their file: #file/<absolute path of the .jsonl>.
  function showFile(main, path) {
    const row = index.episodes.find((e) => e.file === path);
    if (row) location.replace("#episode/" + row.key);
    else fail(`No episode of this site was read from ${path}; build the site over its run with harecap view.`);
  }

  // ---- runs ----------------------------------------------------------------------------
  function showRuns(main) {
    document.title = "Runs · harecap view";
    const rows = index.runs.map((r) => `<tr>
      <td><a href="#episodes?run=${encodeURIComponent(r.id)}">${esc(r.label)}</a><div class="muted small">${esc(r.id)}</div></td>
      <td>${esc(r.method)}</td>
      <td>${esc(r.model)}${r.simulated ? ' <span class="badge sim">SIMULATED</span>' : ""}</td>
      <td>${esc(r.suite)}</td>
      <td class="n">${num(r.episodes)}</td>
      <td class="n">${num(r.success)} <span class="muted">(${pct(r.success, r.finished)})</span></td>
      <td class="n">${num(r.calls)}</td>
      <td class="n">${num(r.tokens)}</td>
      <td class="n">${num(r.fires)}</td>
      <td class="n">${num(r.shortcuts)}</td>
      <td class="n">${num(r.plans)}</td>
      <td class="n ${r.errors ? "bad-text" : ""}">${num(r.errors)}</td>
      <td class="n ${r.unfinished + r.unreadable ? "warn-text" : ""}">${num(r.unfinished + r.unreadable)}</td>
    </tr>`).join("");
    const total = index.episodes.length;
    main.innerHTML = `<h1>Runs</h1>
      <p class="muted">${num(index.runs.length)} runs, ${num(total)} episodes. Success is over finished episodes; tokens are prompt plus completion tokens as the server reported them. Built ${esc(index.generated)} by harecap ${esc(index.version)}.</p>
      <table class="grid" id="runs-table"><thead><tr>
        <th>Run</th><th>Method</th><th>Model</th><th>Suite</th><th class="n">Episodes</th><th class="n">Success</th>
        <th class="n">Calls</th><th class="n">Tokens</th><th class="n">Rule fires</th><th class="n">Shortcuts</th>
        <th class="n">Plan reflexes</th><th class="n">Errors</th><th class="n">Unfinished</th></tr></thead><tbody>${rows}</tbody></table>
      ${comparisonList()}`;
  }

  function comparisonList() {
    if (!index.comparisons.length) return "";
    const items = index.comparisons.map((c) =>
      `<li><a href="#pairs?c=${c.id}">${esc(runLabel(c.method))} vs ${esc(runLabel(c.base))}</a> <span class="muted">(${c.pairs.length} shared tasks)</span></li>`).join("");
    return `<h2>Paired comparisons</h2><ul class="plain">${items}</ul>`;
  }

  // ---- episode table -------------------------------------------------------------------
  const COLUMNS = [
    ["run", "Run"], ["task", "Task"], ["sample", "Sample", "n"], ["success", "Success"],
    ["termination", "Ending"], ["steps", "Steps", "n"], ["calls", "Calls", "n"],
    ["grounding_calls", "Grounding calls", "n"], ["tokens", "Tokens", "n"],
    ["fires", "Rule fires", "n"], ["shortcuts", "Shortcuts", "n"], ["plans", "Plan reflexes", "n"],
  ];
  const ALIASES = { term: "termination", ending: "termination", ok: "success", rules: "fires", grounding: "grounding_calls", plan_reflexes: "plans" };

  function parseQuery(text) {
    const tests = [];
    for (const word of (text || "").trim().split(/\s+/).filter(Boolean)) {
      const m = word.match(/^([a-z_]+)(>=|<=|!=|=|>|<|:)(.+)$/);
      if (!m) {
        const needle = word.toLowerCase();
        tests.push((r) => r.task.toLowerCase().includes(needle));
        continue;
      }
      const field = ALIASES[m[1]] || m[1];
      const op = m[2];
      const value = m[3];
      tests.push((r) => {
        let have = r[field];
        if (have === undefined) return false;
        if (typeof have === "boolean") return have === /^(yes|true|1|y)$/i.test(value) ? op !== "!=" : op === "!=";
        if (typeof have === "number" && op !== ":") {
          const v = Number(value);
          return { ">": have > v, "<": have < v, ">=": have >= v, "<=": have <= v, "=": have === v, "!=": have !== v }[op];
        }
        have = String(have).toLowerCase();
        const v = value.toLowerCase();
        return op === "!=" ? have !== v : op === "=" ? have === v : have.includes(v);
      });
    }
    return (r) => tests.every((t) => t(r));
  }

  const PAGE = 200;
  // One page of rows at a time keeps a table of thousands of episodes quick to draw.

  function showEpisodes(main, _arg, p) {
    document.title = "Episodes · harecap view";
    const endings = [...new Set(index.episodes.map((e) => e.termination))].sort();
    const runOptions = index.runs.map((r) => `<option value="${esc(r.id)}">${esc(r.label)} (${esc(r.id)})</option>`).join("");
    main.innerHTML = `<h1>Episodes</h1>
      <div class="filters">
        <label>Run <select id="f-run"><option value="">all runs</option>${runOptions}</select></label>
        <label>Success <select id="f-success"><option value="">any</option><option value="yes">yes</option><option value="no">no</option></select></label>
        <label>Ending <select id="f-end"><option value="">any</option>${endings.map((t) => `<option>${esc(t)}</option>`).join("")}</select></label>
        <label class="grow">Filter <input id="f-q" type="search" placeholder="task text, or e.g. calls>20 tokens<50000 fires>0 shortcuts=0"></label>
      </div>
      <p class="muted small">Words match the task; <code>field&gt;n</code>, <code>&lt;</code>, <code>&gt;=</code>, <code>&lt;=</code>, <code>=</code>, <code>!=</code> test a column (calls, tokens, fires, shortcuts, plans, steps, grounding, sample); <code>field:text</code> matches text. Click a header to sort.</p>
      <div class="pager"><span id="ep-count" class="count"></span><span id="ep-pages"></span></div>
      <table class="grid" id="episodes-table"><thead><tr>${COLUMNS.map(([k, t, c]) => `<th data-sort="${k}" class="${c || ""}">${t}</th>`).join("")}</tr></thead><tbody></tbody></table>`;
    const state = { run: p.run || "", success: p.success || "", end: p.end || "", q: p.q || "", sort: p.sort || "", dir: p.dir || "asc", page: p.page || "" };
    const controls = { run: "f-run", success: "f-success", end: "f-end", q: "f-q" };
    for (const [name, id] of Object.entries(controls)) {
      const el = document.getElementById(id);
      el.value = state[name];
      el.addEventListener("input", () => { state[name] = el.value; state.page = ""; draw(); });
    }
    main.querySelectorAll("th[data-sort]").forEach((th) => th.addEventListener("click", () => {
      state.dir = state.sort === th.dataset.sort && state.dir === "asc" ? "desc" : "asc";
      state.sort = th.dataset.sort;
      state.page = "";
      draw();
    }));
    function draw() {
      const test = parseQuery(state.q);
      let rows = index.episodes.filter((r) =>
        (!state.run || r.run === state.run) &&
        (!state.success || r.success === (state.success === "yes")) &&
        (!state.end || r.termination === state.end) && test(r));
      if (state.sort) {
        const k = state.sort;
        const sign = state.dir === "asc" ? 1 : -1;
        rows = rows.slice().sort((a, b) => {
          const x = k === "run" ? runLabel(a.run) : a[k];
          const y = k === "run" ? runLabel(b.run) : b[k];
          return (x < y ? -1 : x > y ? 1 : 0) * sign || (a.key < b.key ? -1 : 1);
        });
      }
      main.querySelectorAll("th[data-sort]").forEach((th) => {
        th.classList.toggle("sorted", th.dataset.sort === state.sort);
        th.dataset.dir = th.dataset.sort === state.sort ? state.dir : "";
      });
      document.getElementById("ep-count").textContent = `${rows.length} of ${index.episodes.length} episodes`;
      const pages = Math.max(1, Math.ceil(rows.length / PAGE));
      const at = Math.min(Math.max(0, Number(state.page || 1) - 1), pages - 1);
      const shown = rows.slice(at * PAGE, (at + 1) * PAGE);
      const pager = document.getElementById("ep-pages");
      pager.innerHTML = pages > 1 ? `<button data-page="${at}" ${at ? "" : "disabled"}>‹ previous</button>
        rows ${at * PAGE + 1}-${at * PAGE + shown.length}, page ${at + 1} of ${pages}
        <button data-page="${at + 2}" ${at + 1 < pages ? "" : "disabled"}>next ›</button>` : "";
      pager.querySelectorAll("button").forEach((b) => b.addEventListener("click", () => { state.page = b.dataset.page; draw(); window.scrollTo(0, 0); }));
      main.querySelector("#episodes-table tbody").innerHTML = shown.map((r) => `<tr data-key="${esc(r.key)}">
        <td>${esc(runLabel(r.run))}</td><td>${epLink(r.key, r.task)}</td><td class="n">${r.sample}</td>
        <td>${okBadge(r.success)}</td><td>${endBadge(r)}</td><td class="n">${num(r.steps)}</td>
        <td class="n">${num(r.calls)}</td><td class="n">${num(r.grounding_calls)}</td><td class="n">${num(r.tokens)}</td>
        <td class="n">${num(r.fires)}</td><td class="n">${num(r.shortcuts)}</td><td class="n">${num(r.plans)}</td></tr>`).join("");
      const q = new URLSearchParams(Object.entries(state).filter(([, v]) => v)).toString();
      history.replaceState(null, "", "#episodes" + (q ? "?" + q : ""));
    }
    draw();
  }

  // ---- plan tree -----------------------------------------------------------------------
  function treeHtml(nodes, options) {
    if (!nodes.length) return `<p class="muted">No plan tree: this agent does not plan recursively (a flat baseline), or the episode stopped before its first node.</p>`;
    const byId = Object.fromEntries(nodes.map((n) => [n.id, n]));
    const roots = nodes.filter((n) => !byId[n.parent]);
    const mark = options.mark || {};
    function one(n) {
      const leaf = !n.children.length;
      const g = n.grounding;
      const declined = [...(g ? g.abstained : []), ...(n.plan_declined ? [n.plan_declined] : [])];
      const abst = declined.length ? `<span class="abst" title="grounders and plan reflexes that declined first">declined: ${declined.map(esc).join("; ")}</span>` : "";
      const cost = n.calls.length ? `<span class="cost" title="calls made at this node, prompt+completion tokens">${n.calls.length} call${n.calls.length > 1 ? "s" : ""} · ${num(n.tokens)} tok</span>` : "";
      const sub = !leaf ? `<span class="cost sub" title="calls in the whole subtree">subtree ${n.subtree_calls} · ${num(n.subtree_tokens)} tok</span>` : "";
      const ground = leaf ? sourceBadge(g) : "";
      const action = leaf && g && g.action && g.action !== n.task ? `<span class="action">→ ${esc(g.action)}</span>` : "";
      const pop = n.pop && n.pop !== "executed" ? `<span class="badge pop">${esc(n.pop)}</span>` : "";
      const notes = n.notes.map((x) => `<span class="badge note" title="${esc(x.text)}">${esc(x.kind)}</span>`).join("");
      const steps = n.steps.length ? `<span class="muted small">step ${n.steps.join(", ")}</span>` : "";
      const extra = mark[n.id] ? ` ${mark[n.id]}` : "";
      const kids = leaf ? "" : `<ul>${n.children.map((c) => byId[c]).filter(Boolean).map(one).join("")}</ul>`;
      return `<li class="${leaf ? "leaf" : "inner open"}${extra}" data-node="${esc(n.id)}">
        <div class="row">${leaf ? '<span class="twist none"></span>' : '<button class="twist" aria-label="fold">▾</button>'}
        <span class="nid">${esc(n.id)}</span><span class="depth">d${n.depth}</span>
        <span class="task">${esc(n.task)}</span>${action}${ground}${planBadge(n.plan)}${cost}${sub}${pop}${notes}${steps}${abst}</div>${kids}</li>`;
    }
    return `<ul class="tree">${roots.map(one).join("")}</ul>`;
  }

  function wireTree(root, onSelect) {
    root.querySelectorAll(".tree button.twist").forEach((b) => b.addEventListener("click", (ev) => {
      ev.stopPropagation();
      const li = b.closest("li");
      li.classList.toggle("open");
      b.textContent = li.classList.contains("open") ? "▾" : "▸";
    }));
    if (!onSelect) return;
    root.querySelectorAll(".tree .row").forEach((row) => row.addEventListener("click", () => {
      root.querySelectorAll(".tree li.selected").forEach((x) => x.classList.remove("selected"));
      const li = row.closest("li");
      li.classList.add("selected");
      onSelect(li.dataset.node);
    }));
  }

  function callHtml(c) {
    const sub = c.subtasks ? (c.subtasks.length ? `<ol class="subtasks">${c.subtasks.map((s) => `<li>${esc(s)}</li>`).join("")}</ol>` : `<p class="muted small">subtasks: [] (done)</p>`) : "";
    const think = c.think ? `<p class="think">${esc(c.think)}</p>` : "";
    const reply = c.reply ? `<pre class="reply">${esc(c.reply)}</pre>` : "";
    const err = c.parse_error ? `<p class="problem small">parse error: ${esc(c.parse_error)}</p>` : "";
    const flags = [c.grounding ? '<span class="badge src-model">leaf grounding call</span>' : "", c.from_cache ? '<span class="badge note">from cache</span>' : "", c.retries ? `<span class="badge warn">${c.retries} retries</span>` : ""].join("");
    return `<div class="call" data-call="${c.id}"><div class="call-head"><b>call #${c.id}</b> <span class="kind">${esc(c.kind)}</span> ${flags}
      <span class="cost">${num(c.prompt)} prompt + ${num(c.completion)} completion${c.cached !== null ? ` (${num(c.cached)} cached)` : ""} · ${c.latency}s</span></div>${think}${sub}${reply}${err}</div>`;
  }

  // ---- episode page --------------------------------------------------------------------
  function showEpisode(main, key) {
    document.title = key + " · harecap view";
    main.innerHTML = `<p class="muted">Loading episode ${esc(key)}…</p>`;
    load("ep/" + key).then((ep) => renderEpisode(main, key, ep)).catch((e) => fail(`Episode ${key}: ${e.message}`));
  }

  function pairsOf(key) {
    const out = [];
    for (const c of index.comparisons) for (const p of c.pairs) if (p.base === key || p.method === key) out.push([c, p]);
    return out;
  }

  function renderEpisode(main, key, ep) {
    const s = ep.summary;
    const st = ep.start || {};
    const pairs = pairsOf(key).map(([c, p]) => `<a href="#pair/${p.id}">paired: ${esc(runLabel(c.method))} vs ${esc(runLabel(c.base))}</a>`).join(" · ");
    const report = index.report ? ` · <a href="${esc(index.report)}">report</a>` : "";
    const stats = [["steps", s.steps], ["calls", s.calls], ["grounding calls", s.grounding_calls], ["tokens", s.tokens], ["rule fires", s.fires], ["shortcuts", s.shortcuts], ["plan reflexes", s.plans], ["plan nodes", s.nodes], ["max depth", s.depth]]
      .map(([k, v]) => `<div class="stat"><b data-stat="${k}">${num(v)}</b><span>${k}</span></div>`).join("");
    const problem = s.problem ? `<p class="problem">${esc(s.problem)}</p>` : "";
    main.innerHTML = `<div class="crumbs"><a href="#episodes?run=${encodeURIComponent(s.run)}">← ${esc(runLabel(s.run))}</a>${report}${pairs ? " · " + pairs : ""}</div>
      <h1 class="ep-title">${esc(s.task)} <span class="muted">sample ${s.sample}</span> ${okBadge(s.success)} ${endBadge(s)}</h1>
      <p class="goal"><b>Goal:</b> ${esc(st.goal || "?")}</p>
      <p class="muted small">${esc(st.label || "")} · ${esc(st.model || "")}${st.simulated ? ' <span class="badge sim">SIMULATED</span>' : ""} · ${esc(st.suite || "")} · seed ${esc(st.seed)} · max ${esc(st.max_steps)} steps · <span class="mono">${esc(ep.file)}</span></p>
      ${problem}<div class="stats">${stats}</div>
      <div class="split"><section class="pane"><h2>Plan tree</h2>
        <p class="muted small">Click a node for its calls; ▾ folds a subtree. Leaves show how their action was chosen.</p>
        <div id="tree">${treeHtml(ep.nodes, {})}</div><div id="node-panel">${ep.nodes.length ? "" : `<h3>The ${ep.calls.length} calls</h3>${ep.calls.map(callHtml).join("")}`}</div></section>
        <section class="pane"><h2>Step timeline</h2><div id="timeline">${timelineHtml(ep)}</div></section></div>
      <details class="all-calls" id="all-calls"><summary>All ${ep.calls.length} calls</summary></details>`;
    const all = main.querySelector("#all-calls");
    all.addEventListener("toggle", () => {
      if (all.open && !all.dataset.drawn) {
        all.insertAdjacentHTML("beforeend", ep.calls.map(callHtml).join(""));
        all.dataset.drawn = "1";
      }
    });
    const callById = Object.fromEntries(ep.calls.map((c) => [String(c.id), c]));
    main.querySelector("#timeline").addEventListener("toggle", (ev) => {
      const fold = ev.target;
      if (!fold.open || !fold.dataset.calls || fold.dataset.drawn) return;
      fold.insertAdjacentHTML("beforeend", fold.dataset.calls.split(",").map((i) => callHtml(callById[i])).join(""));
      fold.dataset.drawn = "1";
    }, true);
    const byNode = Object.fromEntries(ep.nodes.map((n) => [n.id, n]));
    wireTree(main.querySelector("#tree"), (id) => {
      const n = byNode[id];
      const calls = ep.calls.filter((c) => c.node === id);
      main.querySelectorAll("#timeline .step").forEach((x) => x.classList.toggle("hl", x.dataset.node === id));
      main.querySelector("#node-panel").innerHTML = `<div class="panel"><h3>${esc(n.id)}: ${esc(n.task)}</h3>
        <p class="muted small">depth ${n.depth} · created by ${n.created_by === null ? "the goal" : "call #" + n.created_by} · left: ${esc(n.pop || "still open")} · ${n.calls.length} calls here, ${n.subtree_calls} in its subtree (${num(n.subtree_tokens)} tokens)</p>
        ${n.grounding ? `<p>Grounding: ${sourceBadge(n.grounding)} ${n.grounding.action ? esc(n.grounding.action) : ""}${n.grounding.abstained.length ? `<br><span class="muted small">declined first: ${n.grounding.abstained.map(esc).join("; ")}</span>` : ""}</p>` : ""}
        ${n.plan ? `<p class="plan-use">Subtasks: ${planBadge(n.plan)} instead of a DOWN call</p><ol class="plan-subtasks">${n.plan.subtasks.map((t) => `<li>${esc(t)}</li>`).join("")}</ol>` : ""}
        ${n.plan_declined ? `<p class="muted small">plan reflex declined: ${esc(n.plan_declined)}</p>` : ""}
        ${n.notes.map((x) => `<p class="note-row"><span class="badge note">${esc(x.kind)}</span> ${esc(x.text)}</p>`).join("")}
        ${calls.map(callHtml).join("") || '<p class="muted small">No model call at this node.</p>'}</div>`;
    });
  }

  // The calls made before a step, drawn when their fold opens (see renderEpisode).
  const stepCalls = (ids) => ids.length ? `<details class="step-calls" data-calls="${ids.join(",")}"><summary>${ids.length === 1 ? "the call" : `the ${ids.length} calls`}</summary></details>` : "";

  function timelineHtml(ep) {
    const open = ep.end ? "" : `<div class="tl unfinished">No <code>episode_end</code>: the episode did not finish (its process stopped, or it is still running). Above is what it did until then.</div>`;
    if (!ep.timeline.length) return '<p class="muted">No steps.</p>' + open;
    return ep.timeline.map((x) => {
      if (x.type === "note") return `<div class="tl note-row"><span class="badge note">${esc(x.kind)}</span> <span class="small">${esc(x.text)}</span></div>`;
      if (x.type === "plan") return `<div class="tl plan-row" data-node="${esc(x.node || "")}">${planBadge(x)} <span class="small">for ${esc(x.node || "")}: ${esc(x.task)} → ${x.subtasks.map(esc).join("; ")}</span></div>`;
      if (x.type === "end") {
        const tb = x.traceback ? `<details><summary>traceback</summary><pre>${esc(x.traceback)}</pre></details>` : "";
        return `<div class="tl end ${x.success ? "ok" : "fail"}"><b>Episode ended:</b> ${esc(x.termination)} after ${x.steps} steps${x.error ? ` — <span class="problem">${esc(x.error)}</span>` : ""}${tb}${stepCalls(x.calls)}</div>`;
      }
      const g = { source: x.source, rule_id: x.rule_id, call_id: x.call_id };
      const cost = x.calls.length ? `<span class="cost">${x.calls.length} call${x.calls.length > 1 ? "s" : ""} before · ${num(x.tokens)} tok</span>` : '<span class="cost free">no call</span>';
      return `<div class="tl step${x.valid ? "" : " invalid"}" data-node="${esc(x.node || "")}" data-t="${x.t}">
        <div class="step-head"><span class="t">${x.t}</span><span class="act">${esc(x.action)}</span>${sourceBadge(g)}${cost}${x.valid ? "" : '<span class="badge bad">invalid</span>'}${x.success ? '<span class="badge ok">success</span>' : ""}</div>
        ${x.node_task && x.node_task !== x.action ? `<div class="muted small">for ${esc(x.node || "")}: ${esc(x.node_task)}</div>` : ""}
        <details><summary>observation</summary><pre>${esc(x.observation)}</pre></details>
        <details><summary>${x.valid_actions.length} valid actions</summary><ul class="valid">${x.valid_actions.map((a) => `<li${a === x.action ? ' class="chosen"' : ""}>${esc(a)}</li>`).join("")}</ul></details>${stepCalls(x.calls)}</div>`;
    }).join("") + open;
  }

  // ---- paired view ---------------------------------------------------------------------
  function showPairs(main, _arg, p) {
    document.title = "Paired · harecap view";
    if (!index.comparisons.length) {
      main.innerHTML = `<h1>Paired view</h1><p class="muted">No comparison: pass a ReCAP run and another run (e.g. HaReCAP) of the same suite and model.</p>`;
      return;
    }
    const chosen = index.comparisons.find((c) => c.id === p.c) || index.comparisons[0];
    const options = index.comparisons.map((c) => `<option value="${c.id}"${c === chosen ? " selected" : ""}>${esc(runLabel(c.method))} vs ${esc(runLabel(c.base))}</option>`).join("");
    const rows = Object.fromEntries(index.episodes.map((e) => [e.key, e]));
    const body = chosen.pairs.map((x) => {
      const b = rows[x.base], m = rows[x.method];
      const d = m.calls - b.calls;
      return `<tr><td><a href="#pair/${x.id}">${esc(x.task)}</a></td><td class="n">${x.sample}</td>
        <td>${okBadge(b.success)}</td><td class="n">${num(b.calls)}</td><td class="n">${num(b.tokens)}</td>
        <td>${okBadge(m.success)}</td><td class="n">${num(m.calls)}</td><td class="n">${num(m.tokens)}</td>
        <td class="n ${d < 0 ? "ok-text" : d > 0 ? "bad-text" : ""}">${d > 0 ? "+" : ""}${d}</td><td class="n">${num(m.fires)}</td></tr>`;
    }).join("");
    main.innerHTML = `<h1>Paired view</h1>
      <label>Comparison <select id="f-comp">${options}</select></label>
      <table class="grid" id="pairs-table"><thead><tr><th rowspan="2">Task</th><th rowspan="2" class="n">Sample</th>
      <th colspan="3" class="group">${esc(runLabel(chosen.base))}</th><th colspan="3" class="group">${esc(runLabel(chosen.method))}</th><th rowspan="2" class="n">Δ calls</th><th rowspan="2" class="n">Rule fires</th></tr>
      <tr><th>Success</th><th class="n">Calls</th><th class="n">Tokens</th><th>Success</th><th class="n">Calls</th><th class="n">Tokens</th></tr></thead><tbody>${body}</tbody></table>`;
    document.getElementById("f-comp").addEventListener("change", (ev) => { location.hash = "pairs?c=" + ev.target.value; });
  }

  function showPair(main, id) {
    document.title = "Pair " + id + " · harecap view";
    main.innerHTML = `<p class="muted">Loading the pair…</p>`;
    load("pair/" + id).then((pair) => Promise.all([load("ep/" + pair.base.key), load("ep/" + pair.method.key)]).then(([b, m]) => renderPair(main, pair, b, m)))
      .catch((e) => fail(`Pair ${id}: ${e.message}`));
  }

  function renderPair(main, pair, base, method) {
    const sides = [pair.base, pair.method];
    const kinds = [...new Set(sides.flatMap((s) => Object.keys(s.by_kind)))].sort();
    const line = (name, f) => `<tr><th>${name}</th>${sides.map((s) => `<td class="n">${f(s)}</td>`).join("")}</tr>`;
    const table = `<table class="grid compact" id="pair-sum"><thead><tr><th></th>${sides.map((s) => `<th class="n">${epLink(s.key, s.label)}</th>`).join("")}</tr></thead><tbody>
      ${line("success", (s) => okBadge(s.success))}${line("ending", (s) => esc(s.termination))}${line("steps", (s) => num(s.steps))}
      ${line("calls", (s) => `<b>${num(s.calls)}</b>`)}${line("tokens", (s) => num(s.tokens))}${line("leaf grounding calls", (s) => num(s.grounding_calls))}
      ${line("rule fires", (s) => num(s.fires))}${line("exact shortcuts", (s) => num(s.shortcuts))}${line("plan reflexes", (s) => num(s.plans))}
      ${kinds.map((k) => line(`calls: ${esc(k)}`, (s) => num(s.by_kind[k] || 0))).join("")}</tbody></table>`;
    const removed = pair.removed.length ? `<table class="grid" id="removed"><thead><tr><th>Leaf subtask</th><th>Rule</th><th class="n">Score</th><th>Action</th><th>Call it replaced in ${esc(pair.base.label)}</th></tr></thead><tbody>
      ${pair.removed.map((r) => `<tr><td>${esc(r.task)}</td><td class="mono">${esc(r.rule_id)}</td><td class="n">${r.score === null ? "" : Number(r.score).toFixed(2)}</td><td>${esc(r.action)}</td>
        <td>${r.base_call === null ? '<span class="muted">no model call on this subtask there</span>' : `call #${r.base_call} at ${esc(r.base_node)} (${num(r.base_tokens)} tok)`}</td></tr>`).join("")}</tbody></table>`
      : `<p class="muted">No leaf of ${esc(pair.method.label)} was grounded by a rule here.</p>`;
    const replaced = new Set(pair.removed.map((r) => r.base_node).filter(Boolean));
    const fired = new Set(pair.removed.map((r) => r.node));
    const markB = Object.fromEntries([...replaced].map((n) => [n, "replaced"]));
    const markM = Object.fromEntries([...fired].map((n) => [n, "fired"]));
    main.innerHTML = `<div class="crumbs"><a href="#pairs?c=${esc(pair.id.split("p")[0])}">← paired comparisons</a></div>
      <h1>${esc(pair.task)} <span class="muted">sample ${pair.sample}</span></h1>
      <div class="pair-top"><div>${table}</div><div><h2 class="first">Leaf calls the rules removed</h2>${removed}</div></div>
      <div class="split"><section class="pane" id="pair-base"><h2>${epLink(pair.base.key, pair.base.label)}</h2>${treeHtml(base.nodes, { mark: markB })}</section>
      <section class="pane" id="pair-method"><h2>${epLink(pair.method.key, pair.method.label)}</h2>${treeHtml(method.nodes, { mark: markM })}</section></div>`;
    wireTree(main, null);
  }

  // ---- library -------------------------------------------------------------------------
  function showLibrary(main) {
    document.title = "Library · harecap view";
    main.innerHTML = `<p class="muted">Loading the rules…</p>`;
    load("library").then((lib) => {
      const libs = Object.entries(lib.libraries).map(([p, n]) => `<li class="mono">${esc(p)} <span class="muted">(${n} episodes)</span></li>`).join("");
      const rules = lib.rules.map((r) => {
        const eps = r.episodes.slice(0, 6).map(([k, n]) => `${epLink(k, k)}${n > 1 ? ` ×${n}` : ""}`).join(", ");
        const more = r.episodes.length > 6 ? ` <a href="#episodes?q=fires>0">+${r.episodes.length - 6} more</a>` : "";
        return `<tr><td class="mono">${esc(r.rule_id)}</td><td>${esc(r.task_key)}</td><td>${esc(r.action_key)}</td><td class="n">${r.support ?? ""}</td>
          <td class="n">${num(r.fires)}</td><td class="n">${num(r.episodes.length)}</td><td class="small">${eps}${more}</td></tr>`;
      }).join("");
      const reasons = Object.entries(lib.abstentions).map(([k, n]) => `<tr><td>${esc(k)}</td><td class="n">${num(n)}</td></tr>`).join("");
      main.innerHTML = `<h1>Rule library</h1>
        ${libs ? `<p>Libraries used:</p><ul class="plain">${libs}</ul>` : '<p class="muted">No run used a rule library.</p>'}
        <h2>Rules that fired</h2>
        ${rules ? `<table class="grid" id="rules-table"><thead><tr><th>Rule</th><th>Subtask pattern</th><th>Action pattern</th><th class="n">Support</th><th class="n">Fires</th><th class="n">Episodes</th><th>Where</th></tr></thead><tbody>${rules}</tbody></table>` : '<p class="muted">No rule fired.</p>'}
        <h2>Why the rule grounder declined</h2>
        ${reasons ? `<table class="grid compact" id="abstain-table"><thead><tr><th>Reason</th><th class="n">Leaves</th></tr></thead><tbody>${reasons}</tbody></table>` : '<p class="muted">No abstention recorded.</p>'}`;
    }).catch((e) => fail(`Library: ${e.message}`));
  }

  return { put, load, fail };
})();
