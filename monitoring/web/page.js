// The live page: polls /state.json (asparagus_bridge, monitoring/README.md) and draws it. No
// framework, no build step.
'use strict';

const POLL_MS = 250;
const COLOURS = { harvest: '#3cc83c', discard: '#e63c3c', leave: '#e6c828', none: '#ff78ff' };
let shownImage = 0;

function esc(text) {
  return String(text).replace(/[&<>"']/g, (c) => ({ '&': '&amp;', '<': '&lt;', '>': '&gt;', '"': '&quot;', "'": '&#39;' }[c]));
}

function figures(map) {
  const parts = Object.entries(map || {}).map(([k, v]) => `${esc(k)}=${esc(v)}`);
  return parts.length ? parts.join('<br>') : '-';
}

function fill(id, rows) {
  document.querySelector(`#${id} tbody`).innerHTML = rows.join('');
}

function drawNodes(nodes) {
  fill('nodes', nodes.map((n) => {
    const latency = n.latencies.map((l) => `${esc(l.name)} ${esc(l.p50 || '-')}/${esc(l.p99 || '-')}`).join('<br>') || '-';
    return `<tr data-node="${esc(n.name)}" class="state-${esc(n.state)}"><td>${esc(n.name)}</td>` +
      `<td class="state-${esc(n.state)}">${esc(n.state)}</td><td class="num">${n.age_s.toFixed(1)}</td>` +
      `<td class="num">${n.diagnostics_hz.toFixed(1)}</td><td class="num">${n.instants_hz === null ? '-' : n.instants_hz.toFixed(1)}</td>` +
      `<td>${figures(n.rates)}</td><td>${figures(n.drops)}</td><td>${latency}</td><td>${esc(n.message)}</td></tr>`;
  }));
}

function drawTables(state) {
  fill('tracks', state.tracks.map((t) =>
    `<tr data-track="${t.id}"><td class="num">${t.id}</td><td>${esc(t.state)}</td>` +
    `<td class="${esc(t.decision)}">${esc(t.decision)}</td><td class="num">${(t.x_rig_m * 1e3).toFixed(1)}</td>` +
    `<td class="num">${(t.y_rig_m * 1e3).toFixed(1)}</td><td class="num">${t.stem_length_mm.toFixed(1)}</td>` +
    `<td class="num">${t.stem_sigma_mm.toFixed(1)}</td><td class="num">${t.associated_frames}</td>` +
    `<td class="num">${t.missed_frames}</td></tr>`));
  document.getElementById('tracks-info').textContent = `${state.tracks.length} in the latest instant`;
  fill('targets', state.targets.map((t) =>
    `<tr data-target="${t.track_id}"><td class="num">${t.track_id}</td><td class="${esc(t.decision)}">${esc(t.decision)}</td>` +
    `<td class="num">${t.stem_length_mm.toFixed(1)}</td><td class="num">${t.stem_sigma_mm.toFixed(1)}</td>` +
    `<td>${t.uncertain ? 'yes' : ''}</td><td>${t.reachable ? '' : 'no'}</td><td class="num">${t.age_s.toFixed(1)}</td></tr>`));
  document.getElementById('targets-info').textContent = `${state.targets_received} received, newest first`;
  fill('topics', state.topics.map((t) =>
    `<tr data-topic="${esc(t.topic)}"><td>${esc(t.topic)}</td><td class="num">${t.writers}</td>` +
    `<td class="num">${t.received}</td><td class="${t.state === 'ok' ? 'state-OK' : 'problem'}">${esc(t.state)}</td></tr>`));
}

function drawOverlay(state) {
  const canvas = document.getElementById('overlay');
  const image = state.image;
  document.getElementById('overlay-problem').textContent = image && image.overlay_problem ? image.overlay_problem : '';
  if (!image) return;
  canvas.width = image.width;
  canvas.height = image.height;
  const g = canvas.getContext('2d');
  g.clearRect(0, 0, canvas.width, canvas.height);
  if (image.overlay_problem) return;
  const o = state.overlay;
  g.fillStyle = '#00e5ff';
  for (const [u, v] of o.hypotheses) {
    g.beginPath();
    g.arc(u, v, 4, 0, 2 * Math.PI);
    g.fill();
  }
  g.lineWidth = 2;
  for (const t of o.tracks) {
    g.strokeStyle = COLOURS[t.decision] || COLOURS.none;
    g.beginPath();
    g.ellipse(t.px[0], t.px[1], Math.max(3, t.ellipse.a), Math.max(3, t.ellipse.b), t.ellipse.angle, 0, 2 * Math.PI);
    g.stroke();
    g.fillStyle = g.strokeStyle;
    g.font = '14px sans-serif';
    g.fillText(String(t.id), t.px[0] + 8, t.px[1] - 8);
  }
  g.lineWidth = 3;
  for (const t of o.targets) {
    g.strokeStyle = COLOURS[t.decision] || '#fff';
    g.beginPath();
    g.moveTo(t.px[0] - 10, t.px[1]);
    g.lineTo(t.px[0] + 10, t.px[1]);
    g.moveTo(t.px[0], t.px[1] - 10);
    g.lineTo(t.px[0], t.px[1] + 10);
    g.stroke();
  }
}

function drawImage(state) {
  const image = state.image;
  const info = document.getElementById('image-info');
  if (!image) {
    info.textContent = 'no image yet';
    return;
  }
  info.textContent = `${image.width} x ${image.height}, #${image.id}, ${image.age_s.toFixed(1)} s old`;
  if (image.id !== shownImage) {
    const img = document.getElementById('ground-image');
    img.src = `ground_image.png?id=${image.id}`;
    shownImage = image.id;
  }
}

function drawLatency(latency) {
  const canvas = document.getElementById('latency');
  const g = canvas.getContext('2d');
  const w = canvas.width, h = canvas.height, pad = 28;
  g.clearRect(0, 0, w, h);
  const series = [[latency.trigger_to_hypotheses_ms, '#00e5ff'], [latency.trigger_to_targets_ms, '#ffb347']];
  let top = 10;
  for (const [points] of series) for (const p of points) top = Math.max(top, p[1]);
  top = Math.ceil(top / 10) * 10;
  g.fillStyle = '#9aa';
  g.font = '11px sans-serif';
  g.fillText(`${top} ms`, 2, 10);
  g.fillText('0', 2, h - 4);
  g.fillText(`-${latency.window_s} s`, pad, h - 4);
  g.fillText('now', w - 24, h - 4);
  const x = (t) => pad + (w - pad - 4) * (1 + t / latency.window_s);
  const y = (v) => h - 14 - (h - 24) * v / top;
  for (const [points, colour] of series) {
    g.strokeStyle = colour;
    g.beginPath();
    points.forEach((p, i) => (i ? g.lineTo(x(p[0]), y(p[1])) : g.moveTo(x(p[0]), y(p[1]))));
    g.stroke();
  }
  const last = (s) => (s.length ? `${s[s.length - 1][1].toFixed(1)} ms` : '-');
  document.getElementById('latency-now').textContent =
    `  latest: ${last(latency.trigger_to_hypotheses_ms)} / ${last(latency.trigger_to_targets_ms)}`;
}

function setConnection(ok, text) {
  const c = document.getElementById('connection');
  c.className = ok ? 'state-OK' : 'state-STALE';
  c.textContent = text;
}

async function poll() {
  try {
    const response = await fetch('state.json', { cache: 'no-store', signal: AbortSignal.timeout(2000) });
    if (!response.ok) throw new Error(`HTTP ${response.status}`);
    const state = await response.json();
    setConnection(true, 'live');
    document.getElementById('clock').textContent = new Date(state.now_ns / 1e6).toLocaleTimeString();
    drawImage(state);
    drawOverlay(state);
    drawNodes(state.nodes);
    drawTables(state);
    drawLatency(state.latency);
  } catch (e) {
    setConnection(false, `bridge unreachable (${e.message}): the figures below are old`);
  }
  setTimeout(poll, POLL_MS);
}

poll();
