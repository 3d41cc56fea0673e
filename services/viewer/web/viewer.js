// The msact viewer page: polls /api/live, draws every camera with the attention points over the
// frame they were computed on, plots the joints, and drives the recorder and dataset browser.
// window.msactViewer.state says what was drawn (tests read it beside a screenshot).
'use strict';

const POINT_COLOURS = ['#ff3b30', '#34c759', '#0a84ff', '#ffcc00', '#bf5af2', '#00e5ff',
                       '#ff9f0a', '#ff2d95'];
const CAMERA_WIDTH_PX = 320;  // each camera is drawn this wide, whatever its resolution
const POLL_MS = 100;

const $ = (id) => document.getElementById(id);
const state = { cameras: {}, joint_samples: 0, polls: 0, live: null, paused: false };
window.msactViewer = { state };

// ---- drawing helpers --------------------------------------------------------------------
function drawOverlay(ctx, overlay, scale, showFuture) {
  const drawn = [];
  overlay.points_px.forEach((p, n) => {
    const colour = POINT_COLOURS[n % POINT_COLOURS.length];
    if (showFuture && overlay.future_px.length > 0) {
      ctx.strokeStyle = colour;
      ctx.globalAlpha = 0.75;
      ctx.lineWidth = 2;
      ctx.beginPath();
      ctx.moveTo(p[0] * scale, p[1] * scale);
      overlay.future_px.forEach((step) => ctx.lineTo(step[n][0] * scale, step[n][1] * scale));
      ctx.stroke();
      const last = overlay.future_px[overlay.future_px.length - 1][n];
      ctx.beginPath();
      ctx.arc(last[0] * scale, last[1] * scale, 3, 0, 2 * Math.PI);
      ctx.stroke();
      ctx.globalAlpha = 1;
    }
    const x = p[0] * scale, y = p[1] * scale;
    ctx.fillStyle = colour;
    ctx.beginPath();
    ctx.arc(x, y, 6, 0, 2 * Math.PI);
    ctx.fill();
    ctx.strokeStyle = 'white';
    ctx.lineWidth = 1.5;
    ctx.beginPath();
    ctx.arc(x, y, 7.5, 0, 2 * Math.PI);
    ctx.stroke();
    drawn.push({ x, y, colour });
  });
  return drawn;
}

// One small plot per joint: series = [{t, values, dash, colour}], times in s relative to 0.
function plotJoints(container, names, series, t0, t1, marks, cursor) {
  if (container.children.length !== names.length) {
    container.innerHTML = '';
    names.forEach((name) => {
      const div = document.createElement('div');
      div.className = 'joint';
      div.innerHTML = `<div class="name">${name}</div><canvas width="220" height="80"></canvas>`;
      container.appendChild(div);
    });
  }
  names.forEach((name, j) => {
    const canvas = container.children[j].querySelector('canvas');
    const ctx = canvas.getContext('2d');
    const w = canvas.width, h = canvas.height;
    ctx.fillStyle = '#0d0f12';
    ctx.fillRect(0, 0, w, h);
    let lo = Infinity, hi = -Infinity;
    series.forEach((s) => s.values.forEach((v) => { lo = Math.min(lo, v[j]); hi = Math.max(hi, v[j]); }));
    if (!isFinite(lo)) return;
    const pad = Math.max((hi - lo) * 0.1, 0.02);
    lo -= pad; hi += pad;
    const X = (t) => ((t - t0) / (t1 - t0)) * w;
    const Y = (v) => h - ((v - lo) / (hi - lo)) * h;
    ctx.fillStyle = 'rgba(255,59,48,0.35)';
    (marks.holding || []).forEach((t) => ctx.fillRect(X(t), 0, 3, h));
    ctx.fillStyle = '#ff3b30';
    (marks.rejected || []).forEach((t) => ctx.fillRect(X(t) - 1, 0, 3, 8));
    series.forEach((s) => {
      ctx.strokeStyle = s.colour;
      ctx.setLineDash(s.dash);
      ctx.lineWidth = 1.5;
      ctx.beginPath();
      s.values.forEach((v, i) => (i ? ctx.lineTo(X(s.t[i]), Y(v[j])) : ctx.moveTo(X(s.t[i]), Y(v[j]))));
      ctx.stroke();
    });
    ctx.setLineDash([]);
    if (cursor !== undefined) {
      ctx.strokeStyle = '#ffffff';
      ctx.beginPath(); ctx.moveTo(X(cursor), 0); ctx.lineTo(X(cursor), h); ctx.stroke();
    }
  });
}

// ---- live page --------------------------------------------------------------------------
function cameraView(name) {
  let view = state.cameras[name];
  if (view) return view;
  const div = document.createElement('div');
  div.className = 'camera';
  div.innerHTML = `<canvas></canvas><div class="caption"></div>`;
  $('cameras').appendChild(div);
  view = state.cameras[name] = {
    canvas: div.querySelector('canvas'), caption: div.querySelector('.caption'),
    displayed_seq: -1, displayed_utime: 0, frames_drawn: 0, loading: false, points: [],
    overlay_attention_seq: -1,
  };
  view.canvas.id = 'camera-' + name;
  return view;
}

async function showFrame(camera, view, seq, overlay) {
  view.loading = true;
  try {
    const response = await fetch(`/api/frame?camera=${encodeURIComponent(camera.name)}&seq=${seq}`);
    if (!response.ok) return;  // the frame left the viewer's buffer: wait for the next one
    const bitmap = await createImageBitmap(await response.blob());
    if (state.paused) return;
    const scale = CAMERA_WIDTH_PX / bitmap.width;
    view.canvas.width = CAMERA_WIDTH_PX;
    view.canvas.height = Math.round(bitmap.height * scale);
    const ctx = view.canvas.getContext('2d');
    ctx.drawImage(bitmap, 0, 0, view.canvas.width, view.canvas.height);
    view.points = overlay ? drawOverlay(ctx, overlay, scale, $('show-future').checked) : [];
    view.overlay_attention_seq = overlay ? overlay.attention_seq : -1;
    view.overlay_frame_utime = overlay ? overlay.frame_utime : 0;
    view.points_px = overlay ? overlay.points_px : [];
    view.displayed_seq = seq;
    view.frames_drawn += 1;
  } finally {
    view.loading = false;
  }
}

function updateCameras(live) {
  live.cameras.forEach((camera) => {
    const view = cameraView(camera.name);
    const overlay = $('show-attention').checked && camera.overlay && camera.overlay.frame_seq >= 0
      ? camera.overlay : null;
    const seq = overlay ? overlay.frame_seq : camera.latest_seq;
    view.caption.className = 'caption' + (camera.stale ? ' stale' : '');
    view.caption.textContent = `${camera.name}  ${camera.width}x${camera.height}  ` +
      `${camera.fps.toFixed(0)} fps  age ${camera.age_ms.toFixed(0)} ms  frame ${seq}` +
      (overlay ? `  · points of frame ${overlay.frame_seq}` : '') +
      (camera.stale ? '  · STALE' : '') + (camera.dropped ? `  · ${camera.dropped} dropped` : '');
    if (!state.paused && seq >= 0 && seq !== view.displayed_seq && !view.loading) {
      showFrame(camera, view, seq, overlay);
    }
  });
}

function updateJoints(joints, now_utime) {
  if (!joints.names.length) return;
  state.joint_samples = joints.state.t_s.length;
  // When the newest plotted state arrived [us since epoch], so a reader can tell the plot moved.
  const t = joints.state.t_s;
  state.joint_newest_utime = t.length ? Math.round(now_utime + t[t.length - 1] * 1e6) : null;
  const series = [
    { t: joints.state.t_s, values: joints.state.values, dash: [], colour: '#5ac8fa' },
    { t: joints.command.t_s, values: joints.command.values, dash: [5, 3], colour: '#ffd60a' },
    { t: joints.leader.t_s, values: joints.leader.values, dash: [1, 3], colour: '#30d158' },
  ];
  plotJoints($('joints'), joints.names, series, -joints.window_s, 0,
             { holding: joints.holding_t_s, rejected: joints.rejected_t_s });
}

function updateServices(live) {
  const rows = live.services.map((s) => {
    const cls = s.silent || s.state === 'ERROR' ? 'bad' : s.state !== 'RUNNING' ? 'warn' : '';
    const state = s.silent ? 'SILENT' : s.state + (s.detail ? ': ' + s.detail : '');
    return `<tr class="${cls}"><td>${esc(s.service)}</td><td>${esc(s.host)}</td><td>${esc(state)}</td>` +
      `<td>${s.received_hz.toFixed(0)}</td><td>${s.received}</td><td>${s.dropped}</td>` +
      `<td>${s.invalid}</td><td>${s.errors}</td><td>${s.restarts}</td><td>${s.silent_for_s.toFixed(1)} s</td></tr>`;
  });
  $('services').tBodies[0].innerHTML = rows.join('');
  const p = live.policy;
  $('policy-summary').textContent = p
    ? `${p.variant} on ${p.device} · end-to-end ${p.end_to_end_mean_ms.toFixed(1)} ms (p99 ${p.end_to_end_p99_ms.toFixed(1)}) · ` +
      `${p.inferences} inferences · ${p.observations_dropped} dropped · ${p.ticks_without_command} ticks without command`
    : 'no POLICY_STATUS';
  $('policy').tBodies[0].innerHTML = p ? p.stages.map((s) =>
    `<tr><td>${esc(s.name)}</td><td>${s.mean_ms.toFixed(2)}</td><td>${s.p99_ms.toFixed(2)}</td></tr>`).join('') : '';
}

function updateRecording(live) {
  const r = live.recorder;
  $('rec-controls').classList.toggle('hidden', !live.allow_control);
  $('rec-readonly').classList.toggle('hidden', live.allow_control);
  $('rec-state').textContent = !r.seen ? 'no recorder running' :
    `${r.state} · episode ${r.episode_index} · ${r.ticks} ticks (${r.elapsed_s.toFixed(1)} s) · ` +
    `${r.dropped_ticks} dropped` + (r.path ? ` · ${r.path}` : '') + (r.error ? ` · ${r.error}` : '');
  $('rec-countdown').textContent = r.countdown_s > 0 ? Math.ceil(r.countdown_s).toString() : '';
  // Once an episode is kept, its quality report from the dataset (when the viewer has one).
  if (r.state === 'IDLE' && r.path && r.path !== state.quality_path && live.dataset_dir) {
    state.quality_path = r.path;
    fetch('/api/dataset').then((response) => response.json()).then((answer) => {
      const name = r.path.split('/').pop();
      const e = (answer.episodes || []).find((x) => x.name === name);
      const q = e && e.quality;
      $('rec-quality').textContent = !q ? '' : `last kept: ${name} · ${q.num_ticks} ticks · ` +
        `${(q.mean_rate_hz || 0).toFixed(1)} Hz${q.rate_ok === 0 ? ' (too slow: record again)' : ''} · ` +
        `${q.dropped_ticks} ticks with a dropped frame · worst gap ${(q.worst_gap_1_ms || 0).toFixed(0)} ms`;
    });
  }
}

function updateHeader(live) {
  $('mode').textContent = live.allow_control ? 'control enabled' : 'read-only';
  $('mode').className = 'badge' + (live.allow_control ? ' bad' : '');
  const t = live.task;
  $('task').textContent = t ? `${t.task} · tick ${t.tick} · stage ${t.reward_stage}/4 ${t.stage_name}` +
    ` · best ${t.max_reward_stage}` + (t.success ? ' · SUCCESS' : '') : 'no sim task';
  $('banners').innerHTML = live.banners.map((b) => `<div class="${b.level}">${esc(b.text)}</div>`).join('');
}

function esc(text) {
  return String(text).replace(/[&<>"]/g, (c) => ({ '&': '&amp;', '<': '&lt;', '>': '&gt;', '"': '&quot;' }[c]));
}

async function poll() {
  try {
    const response = await fetch('/api/live');
    const live = await response.json();
    state.live = live;
    state.polls += 1;
    $('link').textContent = 'live';
    $('link').className = 'badge ok';
    updateHeader(live);
    updateCameras(live);
    if (!state.paused) updateJoints(live.joints, live.now_utime);
    updateServices(live);
    updateRecording(live);
  } catch (error) {
    $('link').textContent = 'viewer unreachable';
    $('link').className = 'badge bad';
  }
  setTimeout(poll, POLL_MS);
}

// ---- recording --------------------------------------------------------------------------
async function recorder(action) {
  const body = {
    action, countdown_s: Number($('rec-countdown-s').value), duration_s: Number($('rec-duration-s').value),
    task: $('rec-task').value,
  };
  const response = await fetch('/api/recorder', {
    method: 'POST', headers: { 'Content-Type': 'application/json', 'X-Msact-Control': '1' },
    body: JSON.stringify(body),
  });
  const answer = await response.json();
  $('rec-message').textContent = response.ok ? '' : answer.error;
  return response.status;
}
window.msactViewer.recorder = recorder;

['start', 'keep', 'redo', 'discard', 'cancel'].forEach((action) => {
  $('rec-' + action).addEventListener('click', () => recorder(action));
});

// The terminal session's keys: Enter/space start (or keep while recording), s keep, r redo,
// q discard; Escape cancels a countdown.
document.addEventListener('keydown', (event) => {
  const live = state.live;
  if (!live || !live.allow_control || ['INPUT', 'TEXTAREA'].includes(event.target.tagName)) return;
  const recording = live.recorder.state === 'RECORDING';
  const actions = { Enter: recording ? 'keep' : 'start', ' ': recording ? 'keep' : 'start',
                    s: 'keep', r: 'redo', q: 'discard', Escape: 'cancel' };
  if (actions[event.key]) {
    event.preventDefault();
    recorder(actions[event.key]);
  }
});

$('pause').addEventListener('click', () => {
  state.paused = !state.paused;
  $('pause').textContent = state.paused ? 'Resume' : 'Pause';
});

// ---- dataset browser --------------------------------------------------------------------
const dataset = { episode: null, request: 0 };

async function loadEpisodes() {
  const response = await fetch('/api/dataset');
  const answer = await response.json();
  if (!response.ok) { $('dataset-dir').textContent = answer.error; return; }
  $('dataset-dir').textContent = answer.dir;
  const body = $('episodes').tBodies[0];
  body.innerHTML = answer.episodes.map((e) => {
    const q = e.quality || {};
    const gap = q.worst_gap_1_ms !== undefined ? q.worst_gap_1_ms.toFixed(0) : '';
    return `<tr data-name="${esc(e.name)}" class="${e.error ? 'bad' : ''}"><td>${esc(e.name)}</td>` +
      `<td>${e.ticks ?? ''}</td><td>${e.image ?? ''}</td><td>${e.storage ?? ''}</td>` +
      `<td>${q.mean_rate_hz !== undefined ? q.mean_rate_hz.toFixed(1) : ''}</td>` +
      `<td>${q.dropped_ticks ?? ''}</td><td>${gap}</td><td>${esc(e.error || (e.complete ? 'complete' : ''))}</td></tr>`;
  }).join('');
  [...body.rows].forEach((row) => row.addEventListener('click', () => openEpisode(row.dataset.name)));
  window.msactViewer.dataset = answer;
}

async function openEpisode(name) {
  const response = await fetch(`/api/dataset/episode?name=${encodeURIComponent(name)}`);
  const episode = await response.json();
  if (!response.ok) { $('dataset-dir').textContent = episode.error; return; }
  dataset.episode = episode;
  $('episode-view').classList.remove('hidden');
  $('episode-title').textContent = `${name} · ${episode.ticks} ticks · ${episode.cameras.join(', ')}`;
  $('scrub').max = Math.max(episode.ticks - 1, 0);
  $('scrub').value = 0;
  $('episode-cameras').innerHTML = episode.cameras.map((c) =>
    `<div class="camera"><canvas id="episode-camera-${esc(c)}"></canvas><div class="caption" id="episode-caption-${esc(c)}"></div></div>`).join('');
  const marks = $('scrub-marks');
  marks.width = 640;
  const ctx = marks.getContext('2d');
  ctx.clearRect(0, 0, marks.width, marks.height);
  ctx.fillStyle = '#ff3b30';
  Object.values(episode.dropped).forEach((ticks) => ticks.forEach((t) =>
    ctx.fillRect((t / Math.max(episode.ticks - 1, 1)) * (marks.width - 2), 0, 2, marks.height)));
  showTick(0);
}

async function showTick(tick) {
  const episode = dataset.episode;
  const request = ++dataset.request;
  $('scrub-label').textContent = `tick ${tick} · ${episode.t_s[tick].toFixed(2)} s`;
  const t = episode.t_s;
  plotJoints($('episode-joints'), episode.joint_names, [
    { t, values: episode.qpos, dash: [], colour: '#5ac8fa' },
    { t, values: episode.action, dash: [5, 3], colour: '#ffd60a' },
  ], t[0], t[t.length - 1] || 1, {}, t[tick]);
  for (const camera of episode.cameras) {
    const response = await fetch(`/api/dataset/frame?name=${encodeURIComponent(episode.name)}` +
                                 `&camera=${encodeURIComponent(camera)}&tick=${tick}`);
    if (!response.ok || request !== dataset.request) continue;
    const bitmap = await createImageBitmap(await response.blob());
    const canvas = $('episode-camera-' + camera);
    canvas.width = CAMERA_WIDTH_PX;
    canvas.height = Math.round(bitmap.height * CAMERA_WIDTH_PX / bitmap.width);
    canvas.getContext('2d').drawImage(bitmap, 0, 0, canvas.width, canvas.height);
    const dropped = episode.dropped[camera] && episode.dropped[camera].includes(tick);
    const caption = $('episode-caption-' + camera);
    caption.textContent = camera + (dropped ? ' · dropped: repeats the previous frame' : '');
    caption.className = 'caption' + (dropped ? ' stale' : '');
  }
  window.msactViewer.state.dataset_tick = tick;
}

$('scrub').addEventListener('input', () => showTick(Number($('scrub').value)));
$('dataset-refresh').addEventListener('click', loadEpisodes);
document.querySelectorAll('.tab').forEach((tab) => tab.addEventListener('click', () => {
  document.querySelectorAll('.tab').forEach((t) => t.classList.toggle('active', t === tab));
  document.querySelectorAll('.page').forEach((p) => p.classList.toggle('hidden', p.id !== tab.dataset.tab));
  if (tab.dataset.tab === 'dataset') loadEpisodes();
}));
window.msactViewer.openEpisode = openEpisode;
window.msactViewer.loadEpisodes = loadEpisodes;

poll();
