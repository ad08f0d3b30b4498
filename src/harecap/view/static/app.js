// harecap view: a static viewer of run directories. No network: data arrives as scripts that
// call harecap.put(name, data), which also works for pages opened from a file.
//
// Every text of the data was written by a model or read from a file, so the page never builds
// HTML by gluing strings: the tagged template h`...` is the only thing that makes HTML, it
// escapes every value put into it (only what h itself made passes as it is), and render() and
// append() are the only places HTML reaches the page. The site's Content-Security-Policy
// (index.html) also refuses inline scripts and event handlers.
"use strict";

const harecap = (() => {
  // ---- the one way to make HTML -------------------------------------------------------
  const TRUSTED = Symbol("made by h");
  class Html {
    constructor(token, text) {
      if (token !== TRUSTED) throw new Error("HTML is made by h`...` only");
      this.text = text;
    }
  }
  const ESCAPES = { "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;", "'": "&#39;", "`": "&#96;" };

  // A value inside h`...`: HTML made by h as it is, a list piece by piece, nothing for
  // null/undefined/false, anything else as escaped text.
  function piece(value) {
    if (value instanceof Html) return value.text;
    if (Array.isArray(value)) return value.map(piece).join("");
    if (value === null || value === undefined || value === false) return "";
    return String(value).replace(/[&<>"'`]/g, (c) => ESCAPES[c]);
  }

  function h(strings, ...values) {
    if (!Array.isArray(strings) || !Array.isArray(strings.raw)) throw new Error("h is a template tag: h`...`");
    let text = strings[0];
    values.forEach((v, i) => { text += piece(v) + strings[i + 1]; });
    return new Html(TRUSTED, text);
  }

  function html(value) {
    if (!(value instanceof Html)) throw new Error("only HTML made by h`...` reaches the page");
    return value.text;
  }
  const render = (el, value) => { el.innerHTML = html(value); };
  const append = (el, value) => { el.insertAdjacentHTML("beforeend", html(value)); };

  // ---- data ----------------------------------------------------------------------------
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

  // Data files are named by slugs (harecap.view.runs.slug): a name from the page address
  // that is not one (.., /, %) loads nothing, so an address cannot run another file's script.
  const SLUG = /^[A-Za-z0-9_.-]+$/;

  function load(name) {
    if (name in store) return Promise.resolve(store[name]);
    if (!name.split("/").every((part) => SLUG.test(part) && part !== "." && part !== "..")) {
      return Promise.reject(new Error("no such page in this site"));
    }
    return new Promise((resolve, reject) => {
      const first = !(name in waiting);
      (waiting[name] = waiting[name] || []).push({ resolve, reject });
      if (!first) return;
      const tag = document.createElement("script");
      tag.src = "data/" + name.split("/").map(encodeURIComponent).join("/") + ".js";
      tag.addEventListener("error", () => {
        (waiting[name] || []).forEach((w) => w.reject(new Error("cannot load " + tag.src)));
        delete waiting[name];
        tag.remove();
      });
      document.head.appendChild(tag);
    });
  }

  function fail(message) {
    render(document.getElementById("main"), h`<p class="problem">${message}</p>`);
  }

  // ---- helpers -------------------------------------------------------------------------
  const FORMAT = new Intl.NumberFormat("en-US");
  const isNum = (n) => typeof n === "number" && Number.isFinite(n);
  // A number of the data as a number; anything else (a string a hostile file put there) as
  // its text, which h escapes.
  const num = (n) => (n === null || n === undefined ? "n/a" : isNum(n) ? FORMAT.format(n) : String(n));
  const fixed = (n, digits) => (isNum(n) ? n.toFixed(digits) : n === null || n === undefined ? "" : String(n));
  const pct = (a, b) => (isNum(a) && isNum(b) && b ? (100 * a / b).toFixed(1) + "%" : "n/a");
  const plural = (n, word, words) => `${num(n)} ${n === 1 ? word : words || word + "s"}`;
  const list = (xs) => (Array.isArray(xs) ? xs : []);
  // A suite or path that may break after its slashes in a narrow column.
  const breakable = (text) => String(text ?? "").split("/").map((part, i) => (i ? h`/<wbr>${part}` : part));
  const runById = (id) => index.runs.find((r) => r.id === id);
  const runName = (id) => { const r = runById(id); return r ? r.name : id; };
  const epLink = (key, text) => h`<a href="#episode/${key}">${text}</a>`;
  const ruleHref = (env, id) => "#library?" + new URLSearchParams({ env: env || "", rule: id || "" }).toString();

  function endBadge(row) {
    const t = row.termination;
    const cls = row.success ? "ok" : t === "unfinished" ? "warn" : t === "error" || t === "unreadable" ? "bad" : "fail";
    return h`<span class="badge ${cls}" title="${row.problem || ""}">${t}</span>`;
  }
  const okBadge = (ok) => h`<span class="badge ${ok ? "ok" : "fail"}">${ok ? "yes" : "no"}</span>`;

  // How a leaf's action was chosen; a rule's badge links to the rule on the library page.
  function sourceBadge(g, env) {
    if (!g) return "";
    if (g.source === "rule") {
      const score = isNum(g.score) ? ` score ${g.score.toFixed(2)}` : "";
      return h`<a class="badge src-rule" href="${ruleHref(env, g.rule_id)}" title="a leaf-reflex rule chose the action; see the legend">rule ${g.rule_id}${score}</a>`;
    }
    if (g.source === "model") {
      const call = g.call_id === null || g.call_id === undefined ? "" : ` call #${g.call_id}`;
      return h`<span class="badge src-model">model${call}</span>`;
    }
    if (g.source === "exact_shortcut") return h`<span class="badge src-exact">exact shortcut</span>`;
    if (g.source === "none") return h`<span class="badge src-none">no action</span>`;
    return h`<span class="badge src-other">${g.source}</span>`;
  }

  // A plan reflex: the node's subtasks came from a learned decomposition, not a DOWN call.
  function planBadge(p) {
    if (!p) return "";
    const support = p.support === null || p.support === undefined ? "" : ` support ${p.support}`;
    return h`<span class="badge src-plan" title="subtasks reused: ${list(p.subtasks).join("; ")}">plan reflex ${p.rule_id || p.planner}${support}</span>`;
  }

  function setNav(name) {
    document.querySelectorAll("[data-nav]").forEach((a) => a.classList.toggle("active", a.dataset.nav === name));
  }

  function params(query) {
    const out = {};
    new URLSearchParams(query || "").forEach((v, k) => { out[k] = v; });
    return out;
  }

  // What the badges and declines mean (the episode and library pages show it).
  const DECLINES = [
    ["exact_shortcut: not_a_valid_action", "the subtask text is not itself one of the valid actions, so ReCAP's exact-name shortcut did not apply. Expected on almost every leaf: the model writes subtasks in its own words. Not an error."],
    ["rules: no_rule", "no rule of the library has this subtask's pattern"],
    ["rules: below_support", "rules have the pattern, but none was seen at least m times (the run's support threshold)"],
    ["rules: no_unique_match", "no rule's action pattern matches exactly one valid action here"],
    ["rules: ambiguous_margin", "the two best rules name different actions and their scores are closer than the margin"],
    ["rules: no_ids / empty_key", "the subtask names no object id (or no word) a rule could key on"],
    ["rules: uncertified", "the rule's certified error bound is above max_error"],
    ["plans: no_plan, below_support, unbound, state_differs, ambiguous", "a plan reflex was asked for this inner node and declined for that reason; the DOWN call was made"],
  ];

  function legend() {
    return h`<details class="legend" id="legend"><summary>What the badges, scores and declines mean</summary>
      <dl>
        <dt><span class="badge src-model">model call #k</span></dt><dd>the model was asked to choose the leaf's action (a leaf grounding call)</dd>
        <dt><span class="badge src-exact">exact shortcut</span></dt><dd>the subtask text was one of the valid actions and ran as it is, with no call</dd>
        <dt><span class="badge src-rule">rule id score s</span></dt><dd>a leaf-reflex rule chose the action with no call. The score is the rule's confidence from its support n (how many episodes showed it): 1.6·(n+1)/(n+2) + 0.1·min(n, 10), from 1.17 at n = 1 to 2.6; the grounder fires the best rule unless another names a different action within the margin. Click it for the rule in the library.</dd>
        <dt><span class="badge src-plan">plan reflex id support n</span></dt><dd>an inner node's subtasks came from a learned decomposition instead of a DOWN call</dd>
        <dt><span class="badge src-none">no action</span></dt><dd>the node ran no action (it was declared done, or could not be grounded)</dd>
        <dt>declined: <i>grounder: reason</i></dt><dd>a grounder looked at the node first and abstained (declined), so the next one, or the model, chose:</dd>
      </dl>
      <table class="grid compact" id="decline-codes"><thead><tr><th>Decline</th><th>Meaning</th></tr></thead>
      <tbody>${DECLINES.map(([k, v]) => h`<tr><td class="mono">${k}</td><td>${v}</td></tr>`)}</tbody></table></details>`;
  }

  // ---- routing -------------------------------------------------------------------------
  function start() {
    document.getElementById("report-link").hidden = !index.report;
    document.getElementById("sim-flag").hidden = !list(index.runs).some((r) => r.simulated);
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
    const pages = { runs: showRuns, episodes: showEpisodes, episode: showEpisode, pairs: showPairs, pair: showPair, library: showLibrary, report: showReport, file: showFile };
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
    const rows = index.runs.map((r) => h`<tr>
      <td><a href="#episodes?run=${encodeURIComponent(r.id)}">${r.name}</a><div class="muted small">${r.id}</div></td>
      <td>${breakable(r.suite)}</td><td>${r.method}</td><td>${r.support || "–"}</td><td>${r.fold || "–"}</td>
      <td>${r.model}${r.simulated ? h` <span class="badge sim">SIMULATED</span>` : ""}</td>
      <td class="n">${num(r.episodes)}</td>
      <td class="n">${num(r.success)} <span class="muted">(${pct(r.success, r.finished)})</span></td>
      <td class="n">${num(r.calls)}</td>
      <td class="n">${num(r.tokens)}</td>
      <td class="n">${num(r.fires)}</td>
      <td class="n">${num(r.shortcuts)}</td>
      <td class="n">${num(r.plans)}</td>
      <td class="n ${r.errors ? "bad-text" : ""}">${num(r.errors)}</td>
      <td class="n ${r.unfinished + r.unreadable ? "warn-text" : ""}">${num(r.unfinished + r.unreadable)}</td>
    </tr>`);
    const report = index.report ? h` The <a href="#report">report</a> of these runs is part of the site.` : "";
    render(main, h`<h1>Runs</h1>
      <p class="muted">${plural(index.runs.length, "run")}, ${plural(index.episodes.length, "episode")}. Success is over finished episodes; tokens are prompt plus completion tokens as the server reported them; m is the rule support threshold. Built ${index.generated} by harecap ${index.version}.${report}</p>
      <div class="scroll"><table class="grid" id="runs-table"><thead><tr>
        <th>Run</th><th>Suite</th><th>Method</th><th>Support m</th><th>Fold</th><th>Model</th><th class="n">Episodes</th><th class="n">Success</th>
        <th class="n">Calls</th><th class="n">Tokens</th><th class="n">Rule fires</th><th class="n">Shortcuts</th>
        <th class="n">Plan reflexes</th><th class="n">Errors</th><th class="n">Not finished</th></tr></thead><tbody>${rows}</tbody></table></div>
      ${comparisonList()}`);
  }

  function comparisonList() {
    if (!index.comparisons.length) return "";
    const items = index.comparisons.map((c) =>
      h`<li><a href="#pairs?c=${c.id}">${c.title}</a> <span class="muted">(${plural(c.pairs.length, "shared task")})</span></li>`);
    return h`<h2>Paired comparisons</h2><ul class="plain" id="comparisons">${items}</ul>`;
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
        tests.push((r) => String(r.task).toLowerCase().includes(needle));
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
    const runOptions = index.runs.map((r) => h`<option value="${r.id}">${r.name} · ${r.suite}</option>`);
    render(main, h`<h1>Episodes</h1>
      <div class="filters">
        <label>Run <select id="f-run"><option value="">all runs</option>${runOptions}</select></label>
        <label>Success <select id="f-success"><option value="">any</option><option value="yes">yes</option><option value="no">no</option></select></label>
        <label>Ending <select id="f-end"><option value="">any</option>${endings.map((t) => h`<option>${t}</option>`)}</select></label>
        <label class="grow">Filter <input id="f-q" type="search" placeholder="task text, or e.g. calls>20 tokens<50000 fires>0 shortcuts=0"></label>
      </div>
      <p class="muted small">Words match the task; <code>field&gt;n</code>, <code>&lt;</code>, <code>&gt;=</code>, <code>&lt;=</code>, <code>=</code>, <code>!=</code> test a column (calls, tokens, fires, shortcuts, plans, steps, grounding, sample); <code>field:text</code> matches text. Click a header to sort.</p>
      <div class="pager"><span id="ep-count" class="count"></span><span id="ep-pages"></span></div>
      <div class="scroll"><table class="grid" id="episodes-table"><thead><tr>${COLUMNS.map(([k, t, c]) => h`<th data-sort="${k}" class="${c || ""}">${t}</th>`)}</tr></thead><tbody></tbody></table></div>`);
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
          const x = k === "run" ? runName(a.run) : a[k];
          const y = k === "run" ? runName(b.run) : b[k];
          return (x < y ? -1 : x > y ? 1 : 0) * sign || (a.key < b.key ? -1 : 1);
        });
      }
      main.querySelectorAll("th[data-sort]").forEach((th) => {
        th.classList.toggle("sorted", th.dataset.sort === state.sort);
        th.dataset.dir = th.dataset.sort === state.sort ? state.dir : "";
      });
      document.getElementById("ep-count").textContent = `${num(rows.length)} of ${plural(index.episodes.length, "episode")}`;
      const pages = Math.max(1, Math.ceil(rows.length / PAGE));
      const at = Math.min(Math.max(0, Number(state.page || 1) - 1), pages - 1);
      const shown = rows.slice(at * PAGE, (at + 1) * PAGE);
      const pager = document.getElementById("ep-pages");
      render(pager, pages > 1 ? h`<button data-page="${at}" ${at ? "" : "disabled"}>‹ previous</button>
        rows ${at * PAGE + 1}-${at * PAGE + shown.length}, page ${at + 1} of ${pages}
        <button data-page="${at + 2}" ${at + 1 < pages ? "" : "disabled"}>next ›</button>` : h``);
      pager.querySelectorAll("button").forEach((b) => b.addEventListener("click", () => { state.page = b.dataset.page; draw(); window.scrollTo(0, 0); }));
      render(main.querySelector("#episodes-table tbody"), h`${shown.map((r) => h`<tr data-key="${r.key}">
        <td>${runName(r.run)}<div class="muted small">${(runById(r.run) || {}).suite}</div></td><td>${epLink(r.key, r.task)}</td><td class="n">${num(r.sample)}</td>
        <td>${okBadge(r.success)}</td><td>${endBadge(r)}</td><td class="n">${num(r.steps)}</td>
        <td class="n">${num(r.calls)}</td><td class="n">${num(r.grounding_calls)}</td><td class="n">${num(r.tokens)}</td>
        <td class="n">${num(r.fires)}</td><td class="n">${num(r.shortcuts)}</td><td class="n">${num(r.plans)}</td></tr>`)}`);
      const q = new URLSearchParams(Object.entries(state).filter(([, v]) => v)).toString();
      history.replaceState(null, "", "#episodes" + (q ? "?" + q : ""));
    }
    draw();
  }

  // ---- plan tree -----------------------------------------------------------------------
  function treeHtml(nodes, options) {
    if (!nodes.length) return h`<p class="muted">No plan tree: this agent does not plan recursively (a flat baseline), or the episode stopped before its first node.</p>`;
    const byId = Object.fromEntries(nodes.map((n) => [n.id, n]));
    const roots = nodes.filter((n) => !byId[n.parent]);
    const mark = options.mark || {};
    const env = options.env;
    function one(n) {
      const leaf = !n.children.length;
      const g = n.grounding;
      const declined = [...(g ? list(g.abstained) : []), ...(n.plan_declined ? [n.plan_declined] : [])];
      const abst = declined.length ? h`<span class="abst" title="grounders and plan reflexes that declined first (see the legend)">declined: ${declined.join("; ")}</span>` : "";
      const cost = n.calls.length ? h`<span class="cost" title="calls made at this node, prompt+completion tokens">${plural(n.calls.length, "call")} · ${num(n.tokens)} tok</span>` : "";
      const sub = !leaf ? h`<span class="cost sub" title="calls in the whole subtree">subtree ${plural(n.subtree_calls, "call")} · ${num(n.subtree_tokens)} tok</span>` : "";
      const ground = leaf ? sourceBadge(g, env) : "";
      const action = leaf && g && g.action && g.action !== n.task ? h`<span class="action">→ ${g.action}</span>` : "";
      const pop = n.pop && n.pop !== "executed" ? h`<span class="badge pop">${n.pop}</span>` : "";
      const notes = n.notes.map((x) => h`<span class="badge note" title="${x.text}">${x.kind}</span>`);
      const steps = n.steps.length ? h`<span class="muted small">step ${n.steps.join(", ")}</span>` : "";
      const extra = mark[n.id] ? ` ${mark[n.id]}` : "";
      const kids = leaf ? "" : h`<ul>${n.children.map((c) => byId[c]).filter(Boolean).map(one)}</ul>`;
      return h`<li class="${leaf ? "leaf" : "inner open"}${extra}" data-node="${n.id}">
        <div class="row">${leaf ? h`<span class="twist none"></span>` : h`<button class="twist" aria-label="fold">▾</button>`}
        <span class="nid">${n.id}</span><span class="depth">d${n.depth}</span>
        <span class="task">${n.task}</span>${action}${ground}${planBadge(n.plan)}${cost}${sub}${pop}${notes}${steps}${abst}</div>${kids}</li>`;
    }
    return h`<ul class="tree">${roots.map(one)}</ul>`;
  }

  function wireTree(root, onSelect) {
    root.querySelectorAll(".tree button.twist").forEach((b) => b.addEventListener("click", (ev) => {
      ev.stopPropagation();
      const li = b.closest("li");
      li.classList.toggle("open");
      b.textContent = li.classList.contains("open") ? "▾" : "▸";
    }));
    if (!onSelect) return;
    root.querySelectorAll(".tree .row").forEach((row) => row.addEventListener("click", (ev) => {
      if (ev.target.closest("a")) return;
      root.querySelectorAll(".tree li.selected").forEach((x) => x.classList.remove("selected"));
      const li = row.closest("li");
      li.classList.add("selected");
      onSelect(li.dataset.node);
    }));
  }

  function callHtml(c) {
    if (!c) return "";
    const sub = c.subtasks ? (c.subtasks.length ? h`<ol class="subtasks">${c.subtasks.map((s) => h`<li>${s}</li>`)}</ol>` : h`<p class="muted small">subtasks: [] (done)</p>`) : "";
    const think = c.think ? h`<p class="think">${c.think}</p>` : "";
    const reply = c.reply ? h`<pre class="reply">${c.reply}</pre>` : "";
    const err = c.parse_error ? h`<p class="problem small">parse error: ${c.parse_error}</p>` : "";
    const flags = [c.grounding ? h`<span class="badge src-model">leaf grounding call</span>` : "", c.from_cache ? h`<span class="badge note">from cache</span>` : "", c.retries ? h`<span class="badge warn">${plural(c.retries, "retry", "retries")}</span>` : ""];
    const cached = c.cached !== null && c.cached !== undefined ? ` (${num(c.cached)} cached)` : "";
    return h`<div class="call" data-call="${c.id}"><div class="call-head"><b>call #${c.id}</b> <span class="kind">${c.kind}</span> ${flags}
      <span class="cost">${num(c.prompt)} prompt + ${num(c.completion)} completion${cached} · ${c.latency}s</span></div>${think}${sub}${reply}${err}</div>`;
  }

  // ---- episode page --------------------------------------------------------------------
  function showEpisode(main, key) {
    document.title = key + " · harecap view";
    render(main, h`<p class="muted">Loading episode ${key}…</p>`);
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
    const pairs = pairsOf(key).map(([c, p]) => h` · <a href="#pair/${p.id}">paired: ${c.title}</a>`);
    const report = index.report ? h` · <a href="#report">report</a>` : "";
    const stats = [["steps", s.steps], ["calls", s.calls], ["grounding calls", s.grounding_calls], ["tokens", s.tokens], ["rule fires", s.fires], ["shortcuts", s.shortcuts], ["plan reflexes", s.plans], ["plan nodes", s.nodes], ["max depth", s.depth]]
      .map(([k, v]) => h`<div class="stat"><b data-stat="${k}">${num(v)}</b><span>${k}</span></div>`);
    const problem = s.problem ? h`<p class="problem">${s.problem}</p>` : "";
    const run = runById(s.run) || {};
    render(main, h`<div class="crumbs"><a href="#episodes?run=${encodeURIComponent(s.run)}">← ${runName(s.run)}</a>${report}${pairs}</div>
      <h1 class="ep-title">${s.task} <span class="muted">sample ${num(s.sample)}</span> ${okBadge(s.success)} ${endBadge(s)}</h1>
      <p class="goal"><b>Goal:</b> ${st.goal || "?"}</p>
      <p class="muted small facts">${st.suite || ""} · ${st.method || ""}${isNum(st.support) ? ` m=${st.support}` : ""}${run.fold ? ` · ${run.fold}` : ""} · ${st.model || ""}${st.simulated ? h` <span class="badge sim">SIMULATED</span>` : ""} · seed ${num(st.seed)} · max ${num(st.max_steps)} steps · <span class="mono">${ep.file}</span></p>
      ${problem}<div class="stats">${stats}</div>${legend()}
      <div class="split"><section class="pane"><h2>Plan tree</h2>
        <p class="muted small">Click a node for its calls; ▾ folds a subtree. Leaves show how their action was chosen.</p>
        <div id="tree">${treeHtml(ep.nodes, { env: st.env })}</div><div id="node-panel">${ep.nodes.length ? "" : h`<h3>The ${plural(ep.calls.length, "call")}</h3>${ep.calls.map(callHtml)}`}</div></section>
        <section class="pane"><h2>Step timeline</h2><div id="timeline">${timelineHtml(ep, st.env)}</div></section></div>
      <details class="all-calls" id="all-calls"><summary>All ${plural(ep.calls.length, "call")}</summary></details>`);
    const all = main.querySelector("#all-calls");
    all.addEventListener("toggle", () => {
      if (all.open && !all.dataset.drawn) {
        append(all, h`${ep.calls.map(callHtml)}`);
        all.dataset.drawn = "1";
      }
    });
    const callById = Object.fromEntries(ep.calls.map((c) => [String(c.id), c]));
    main.querySelector("#timeline").addEventListener("toggle", (ev) => {
      const fold = ev.target;
      if (!fold.open || !fold.dataset.calls || fold.dataset.drawn) return;
      append(fold, h`${fold.dataset.calls.split(",").map((i) => callHtml(callById[i]))}`);
      fold.dataset.drawn = "1";
    }, true);
    const byNode = Object.fromEntries(ep.nodes.map((n) => [n.id, n]));
    wireTree(main.querySelector("#tree"), (id) => {
      const n = byNode[id];
      const calls = ep.calls.filter((c) => c.node === id);
      main.querySelectorAll("#timeline .step").forEach((x) => x.classList.toggle("hl", x.dataset.node === id));
      const g = n.grounding;
      render(main.querySelector("#node-panel"), h`<div class="panel"><h3>${n.id}: ${n.task}</h3>
        <p class="muted small">depth ${n.depth} · created by ${n.created_by === null ? "the goal" : "call #" + n.created_by} · left: ${n.pop || "still open"} · ${plural(n.calls.length, "call")} here, ${num(n.subtree_calls)} in its subtree (${num(n.subtree_tokens)} tokens)</p>
        ${g ? h`<p>Grounding: ${sourceBadge(g, st.env)} ${g.action || ""}${list(g.abstained).length ? h`<br><span class="muted small">declined first: ${g.abstained.join("; ")}</span>` : ""}</p>` : ""}
        ${n.plan ? h`<p class="plan-use">Subtasks: ${planBadge(n.plan)} instead of a DOWN call</p><ol class="plan-subtasks">${n.plan.subtasks.map((t) => h`<li>${t}</li>`)}</ol>` : ""}
        ${n.plan_declined ? h`<p class="muted small">plan reflex declined: ${n.plan_declined}</p>` : ""}
        ${n.notes.map((x) => h`<p class="note-row"><span class="badge note">${x.kind}</span> ${x.text}</p>`)}
        ${calls.length ? calls.map(callHtml) : h`<p class="muted small">No model call at this node.</p>`}</div>`);
    });
  }

  // The calls made before a step, drawn when their fold opens (see renderEpisode).
  const stepCalls = (ids) => ids.length ? h`<details class="step-calls" data-calls="${ids.join(",")}"><summary>${ids.length === 1 ? "the call" : `the ${ids.length} calls`}</summary></details>` : "";

  const TRIMS = { token_budget: "to fit the token budget", ctx_len: "to fit the message window (ctx_len)", server_context: "the server refused the request as too long" };

  function timelineHtml(ep, env) {
    const open = ep.end ? "" : h`<div class="tl unfinished">No <code>episode_end</code>: the episode did not finish (its process stopped, or it is still running). Above is what it did until then.</div>`;
    if (!ep.timeline.length) return h`<p class="muted">No steps.</p>${open}`;
    return h`${ep.timeline.map((x) => {
      if (x.type === "note") return h`<div class="tl note-row"><span class="badge note">${x.kind}</span> <span class="small">${x.text}</span></div>`;
      if (x.type === "trim") {
        const why = TRIMS[x.reason] || x.reason;
        const dev = x.deviation ? h` <span class="muted" title="logged as a deviation from the original implementation">(deviation ${x.deviation})</span>` : "";
        return h`<div class="tl note-row trim-row"><span class="badge note">context trimmed</span> <span class="small">dropped ${plural(x.dropped, "old message")} ${why}; ${num(x.left)} left${dev}</span></div>`;
      }
      if (x.type === "plan") return h`<div class="tl plan-row" data-node="${x.node || ""}">${planBadge(x)} <span class="small">for ${x.node || ""}: ${x.task} → ${list(x.subtasks).join("; ")}</span></div>`;
      if (x.type === "end") {
        const tb = x.traceback ? h`<details><summary>traceback</summary><pre>${x.traceback}</pre></details>` : "";
        return h`<div class="tl end ${x.success ? "ok" : "fail"}"><b>Episode ended:</b> ${x.termination} after ${plural(x.steps, "step")}${x.error ? h` — <span class="problem">${x.error}</span>` : ""}${tb}${stepCalls(x.calls)}</div>`;
      }
      const g = { source: x.source, rule_id: x.rule_id, call_id: x.call_id };
      const cost = x.calls.length ? h`<span class="cost">${plural(x.calls.length, "call")} before · ${num(x.tokens)} tok</span>` : h`<span class="cost free">no call</span>`;
      return h`<div class="tl step${x.valid ? "" : " invalid"}" data-node="${x.node || ""}" data-t="${x.t}">
        <div class="step-head"><span class="t">${x.t}</span><span class="act">${x.action}</span>${sourceBadge(g, env)}${cost}${x.valid ? "" : h`<span class="badge bad">invalid</span>`}${x.success ? h`<span class="badge ok">success</span>` : ""}</div>
        ${x.node_task && x.node_task !== x.action ? h`<div class="muted small">for ${x.node || ""}: ${x.node_task}</div>` : ""}
        <details><summary>observation</summary><pre>${x.observation}</pre></details>
        <details><summary>${plural(x.valid_actions.length, "valid action")}</summary><ul class="valid">${x.valid_actions.map((a) => h`<li class="${a === x.action ? "chosen" : ""}">${a}</li>`)}</ul></details>${stepCalls(x.calls)}</div>`;
    })}${open}`;
  }

  // ---- paired view ---------------------------------------------------------------------
  function showPairs(main, _arg, p) {
    document.title = "Paired · harecap view";
    if (!index.comparisons.length) {
      render(main, h`<h1>Paired view</h1><p class="muted">No comparison: pass a ReCAP run and another run (e.g. HaReCAP) of the same suite and model.</p>`);
      return;
    }
    const chosen = index.comparisons.find((c) => c.id === p.c) || index.comparisons[0];
    const options = index.comparisons.map((c) => h`<option value="${c.id}" ${c === chosen ? "selected" : ""}>${c.title}</option>`);
    const rows = Object.fromEntries(index.episodes.map((e) => [e.key, e]));
    const body = chosen.pairs.map((x) => {
      const b = rows[x.base], m = rows[x.method];
      const d = m.calls - b.calls;
      return h`<tr><td><a href="#pair/${x.id}">${x.task}</a></td><td class="n">${num(x.sample)}</td>
        <td>${okBadge(b.success)}</td><td class="n">${num(b.calls)}</td><td class="n">${num(b.tokens)}</td>
        <td>${okBadge(m.success)}</td><td class="n">${num(m.calls)}</td><td class="n">${num(m.tokens)}</td>
        <td class="n ${d < 0 ? "ok-text" : d > 0 ? "bad-text" : ""}">${d > 0 ? "+" : ""}${num(d)}</td><td class="n">${num(m.fires)}</td></tr>`;
    });
    render(main, h`<h1>Paired view</h1>
      <label class="comp">Comparison <select id="f-comp">${options}</select></label>
      <div class="scroll"><table class="grid" id="pairs-table"><thead><tr><th rowspan="2">Task</th><th rowspan="2" class="n">Sample</th>
      <th colspan="3" class="group">${runName(chosen.base)}</th><th colspan="3" class="group">${runName(chosen.method)}</th><th rowspan="2" class="n">Δ calls</th><th rowspan="2" class="n">Rule fires</th></tr>
      <tr><th>Success</th><th class="n">Calls</th><th class="n">Tokens</th><th>Success</th><th class="n">Calls</th><th class="n">Tokens</th></tr></thead><tbody>${body}</tbody></table></div>`);
    document.getElementById("f-comp").addEventListener("change", (ev) => { location.hash = "pairs?c=" + ev.target.value; });
  }

  function showPair(main, id) {
    document.title = "Pair " + id + " · harecap view";
    render(main, h`<p class="muted">Loading the pair…</p>`);
    load("pair/" + id).then((pair) => Promise.all([load("ep/" + pair.base.key), load("ep/" + pair.method.key)]).then(([b, m]) => renderPair(main, pair, b, m)))
      .catch((e) => fail(`Pair ${id}: ${e.message}`));
  }

  function renderPair(main, pair, base, method) {
    const sides = [pair.base, pair.method];
    const names = sides.map((s) => runName(s.key.split("/")[0]));
    const env = (method.start || {}).env;
    const kinds = [...new Set(sides.flatMap((s) => Object.keys(s.by_kind)))].sort();
    const line = (name, f) => h`<tr><th>${name}</th>${sides.map((s) => h`<td class="n">${f(s)}</td>`)}</tr>`;
    const table = h`<table class="grid compact" id="pair-sum"><thead><tr><th></th>${sides.map((s, i) => h`<th class="n">${epLink(s.key, names[i])}</th>`)}</tr></thead><tbody>
      ${line("success", (s) => okBadge(s.success))}${line("ending", (s) => s.termination)}${line("steps", (s) => num(s.steps))}
      ${line("calls", (s) => h`<b>${num(s.calls)}</b>`)}${line("tokens", (s) => num(s.tokens))}${line("leaf grounding calls", (s) => num(s.grounding_calls))}
      ${line("rule fires", (s) => num(s.fires))}${line("exact shortcuts", (s) => num(s.shortcuts))}${line("plan reflexes", (s) => num(s.plans))}
      ${kinds.map((k) => line(`calls: ${k}`, (s) => num(s.by_kind[k] || 0)))}</tbody></table>`;
    const removed = pair.removed.length ? h`<div class="scroll"><table class="grid" id="removed"><thead><tr><th>Leaf subtask</th><th>Rule</th><th class="n">Score</th><th>Action</th><th>Call it replaced in ${names[0]}</th></tr></thead><tbody>
      ${pair.removed.map((r) => h`<tr><td>${r.task}</td><td class="mono"><a href="${ruleHref(env, r.rule_id)}">${r.rule_id}</a></td><td class="n">${fixed(r.score, 2)}</td><td>${r.action}</td>
        <td>${r.base_call === null ? h`<span class="muted">no model call on this subtask there</span>` : h`call #${r.base_call} at ${r.base_node} (${num(r.base_tokens)} tok)`}</td></tr>`)}</tbody></table></div>`
      : h`<p class="muted">No leaf of ${names[1]} was grounded by a rule here.</p>`;
    const replaced = new Set(pair.removed.map((r) => r.base_node).filter(Boolean));
    const fired = new Set(pair.removed.map((r) => r.node));
    const markB = Object.fromEntries([...replaced].map((n) => [n, "replaced"]));
    const markM = Object.fromEntries([...fired].map((n) => [n, "fired"]));
    render(main, h`<div class="crumbs"><a href="#pairs?c=${pair.id.split("p")[0]}">← paired comparisons</a></div>
      <h1>${pair.task} <span class="muted">sample ${num(pair.sample)}</span></h1>
      <div class="pair-top"><div>${table}</div><div><h2 class="first">Leaf calls the rules removed</h2>${removed}</div></div>
      <div class="split"><section class="pane" id="pair-base"><h2>${epLink(pair.base.key, names[0])}</h2>${treeHtml(base.nodes, { mark: markB, env: (base.start || {}).env })}</section>
      <section class="pane" id="pair-method"><h2>${epLink(pair.method.key, names[1])}</h2>${treeHtml(method.nodes, { mark: markM, env })}</section></div>`);
    wireTree(main, null);
  }

  // ---- library -------------------------------------------------------------------------
  function showLibrary(main, _arg, p) {
    document.title = "Library · harecap view";
    render(main, h`<p class="muted">Loading the rules…</p>`);
    load("library").then((lib) => renderLibrary(main, lib, p)).catch((e) => fail(`Library: ${e.message}`));
  }

  function renderLibrary(main, lib, p) {
    const benchmarks = [...new Set(lib.rules.map((r) => r.benchmark))].sort();
    const env = benchmarks.includes(p.env) ? p.env : benchmarks.length === 1 ? benchmarks[0] : "";
    const libs = Object.entries(lib.libraries).map(([path, n]) => h`<li class="mono">${path} <span class="muted">(${plural(n, "episode")})</span></li>`);
    const reasons = Object.entries(lib.abstentions).map(([k, n]) => h`<tr><td>${k}</td><td class="n">${num(n)}</td></tr>`);
    render(main, h`<h1>Rule library</h1>
      ${libs.length ? h`<p>Libraries used:</p><ul class="plain">${libs}</ul>` : h`<p class="muted">No run used a rule library.</p>`}
      <h2>Rules that fired</h2>
      <div class="filters"><label>Benchmark <select id="f-bench"><option value="">all benchmarks</option>${benchmarks.map((b) => h`<option>${b}</option>`)}</select></label>
      <label>Rule <input id="f-rule" type="search" placeholder="rule id"></label></div>
      <p class="muted small" id="rule-count"></p>
      <div class="scroll"><table class="grid" id="rules-table"><thead><tr><th>Rule</th><th>Benchmark</th><th>Subtask pattern</th><th>Action pattern</th><th class="n" title="episodes the rule was learned from">Support</th><th class="n">Fires</th><th class="n">Episodes</th><th>Where</th></tr></thead><tbody></tbody></table></div>
      <h2>Why the rule grounder declined</h2>
      ${reasons.length ? h`<table class="grid compact" id="abstain-table"><thead><tr><th>Reason</th><th class="n">Leaves</th></tr></thead><tbody>${reasons}</tbody></table>` : h`<p class="muted">No abstention recorded.</p>`}
      ${legend()}`);
    const state = { env, rule: p.rule || "" };
    const bench = document.getElementById("f-bench");
    const rule = document.getElementById("f-rule");
    bench.value = state.env;
    rule.value = state.rule;
    function draw() {
      const shown = lib.rules.filter((r) => (!state.env || r.benchmark === state.env) && (!state.rule || String(r.rule_id) === state.rule));
      document.getElementById("rule-count").textContent = `${num(shown.length)} of ${plural(lib.rules.length, "rule")}`;
      render(main.querySelector("#rules-table tbody"), h`${shown.map((r) => {
        const eps = r.episodes.slice(0, 6).map(([k, n], i) => h`${i ? ", " : ""}${epLink(k, k)}${n > 1 ? ` ×${n}` : ""}`);
        const more = r.episodes.length > 6 ? h` <a href="#episodes?q=fires>0">+${r.episodes.length - 6} more</a>` : "";
        const picked = state.rule && String(r.rule_id) === state.rule ? "picked" : "";
        return h`<tr class="${picked}" data-rule="${r.rule_id}"><td class="mono"><a href="${ruleHref(r.benchmark, r.rule_id)}">${r.rule_id}</a></td><td>${r.benchmark}</td><td>${r.task_key}</td><td>${r.action_key}</td><td class="n">${num(r.support)}</td>
          <td class="n">${num(r.fires)}</td><td class="n">${num(r.episodes.length)}</td><td class="small">${eps}${more}</td></tr>`;
      })}`);
      const q = new URLSearchParams(Object.entries(state).filter(([, v]) => v)).toString();
      history.replaceState(null, "", "#library" + (q ? "?" + q : ""));
    }
    bench.addEventListener("input", () => { state.env = bench.value; draw(); });
    rule.addEventListener("input", () => { state.rule = rule.value.trim(); draw(); });
    draw();
  }

  // ---- report --------------------------------------------------------------------------
  function showReport(main) {
    document.title = "Report · harecap view";
    if (!index.report) {
      render(main, h`<h1>Report</h1><p class="muted">No report: run <code>harecap report RUN_DIR... -o RUN_DIR/report</code>, or pass <code>--report REPORT_DIR</code> to harecap view.</p>`);
      return;
    }
    render(main, h`<p class="muted">Loading the report…</p>`);
    load("report").then((rep) => renderReport(main, rep)).catch((e) => fail(`Report: ${e.message}`));
  }

  // A report's text spans (see harecap.view.report_page): text, code, bold, italic, links.
  // A cell naming exactly one run links to that run's episodes.
  function spans(items) {
    return list(items).map((x) => {
      if ("code" in x) return h`<code>${x.code}</code>`;
      if ("strong" in x) return h`<b>${x.strong}</b>`;
      if ("em" in x) return h`<i>${x.em}</i>`;
      if ("link" in x && x.route) return h`<a href="#${x.route}">${x.link}</a>`;
      if ("link" in x) return h`<a href="${x.href}">${x.link}</a>`;
      const runs = index.runs.filter((r) => r.label === x.text || r.name === x.text);
      if (runs.length === 1) return h`<a href="#episodes?run=${encodeURIComponent(runs[0].id)}" title="this run's episodes">${x.text}</a>`;
      if (runs.length > 1) return h`<a href="#runs" title="${plural(runs.length, "run")} with this label">${x.text}</a>`;
      return x.text;
    });
  }

  function block(b) {
    if (b.type === "h") {
      const text = spans(b.text);
      return [h`<h1>${text}</h1>`, h`<h2>${text}</h2>`, h`<h3>${text}</h3>`][Math.min(Math.max(Number(b.level) || 3, 1), 3) - 1];
    }
    if (b.type === "quote") return h`<blockquote>${spans(b.text)}</blockquote>`;
    if (b.type === "list") return h`<ul>${list(b.items).map((i) => h`<li>${spans(i)}</li>`)}</ul>`;
    if (b.type === "table") {
      const align = list(b.align);
      return h`<div class="scroll"><table class="grid report-table"><thead><tr>${list(b.head).map((c, i) => h`<th class="${align[i] || ""}">${spans(c)}</th>`)}</tr></thead>
        <tbody>${list(b.rows).map((r) => h`<tr>${list(r).map((c, i) => h`<td class="${align[i] || ""}">${spans(c)}</td>`)}</tr>`)}</tbody></table></div>`;
    }
    return h`<p>${spans(b.text)}</p>`;
  }

  function renderReport(main, rep) {
    const plots = list(rep.plots).map((name) => h`<figure><img src="report/${encodeURIComponent(name)}" alt="${name}"><figcaption>${name}</figcaption></figure>`);
    const files = list(rep.files).map((name) => h`<li><a href="report/${encodeURIComponent(name)}">${name}</a></li>`);
    render(main, h`<div class="crumbs"><a href="#runs">← runs</a> · <a href="#episodes">episodes</a> · <a href="#pairs">paired</a></div>
      <p class="muted small">From <span class="mono">${rep.source}</span>. Run labels link to their episodes, episode links open them here.</p>
      <article class="report" id="report">${list(rep.blocks).map(block)}</article>
      ${plots.length ? h`<h2>Plots</h2><div class="plots" id="report-plots">${plots}</div>` : ""}
      ${files.length ? h`<h2>Files</h2><ul class="plain" id="report-files">${files}</ul>` : ""}`);
  }

  load("index").catch(() => fail("data/index.js is missing: rerun harecap view"));
  return { put, load, fail };
})();
