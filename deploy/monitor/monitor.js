// cdhd-monitor page: reads the server-sent-event stream /api/events (docs/monitor.md, "Stream
// format": each message with the keys `cdhd topic echo` prints, units in the keys), draws the device in 3D (three.js), plots the last 10 s (chart.js) and shows the
// operating state, the sources and the nodes. Its own state is mirrored in the data
// attributes of #monitor-status (read by tests/tool/check_monitor_browser.sh).
'use strict';

(function () {
  const WINDOW_S = 10;           // plot history
  const CHART_EVERY_MS = 600;    // chart redraw period (frames arrive at 30-60 Hz)
  const PLOT_PERIOD_S = 0.1;     // one plotted point per series per 100 ms (merged frames)
  const PANEL_EVERY_MS = 200;    // tables and text
  const SCENE_EVERY_MS = 100;    // 3D redraw at most 10 Hz (software WebGL is costly)
  const LOST_AFTER_MS = 2500;    // no frame for this long: the stream is lost
  const FORCE_MM_PER_N = 10;
  const MOMENT_MM_PER_NM = 1000;
  const SOURCE_COLOURS = ['#4fc3f7', '#ffb74d', '#ba68c8', '#81c784', '#e57373', '#fff176',
                          '#90a4ae', '#f06292'];

  const status = document.getElementById('monitor-status');
  const ds = status.dataset;
  const $ = (id) => document.getElementById(id);
  const fmt = (v, d = 1) => (v === null || v === undefined || Number.isNaN(v)) ? '–' :
      Number(v).toFixed(d);
  const esc = (s) => String(s).replace(/[&<>"']/g,
      (c) => ({'&': '&amp;', '<': '&lt;', '>': '&gt;', '"': '&quot;', '\'': '&#39;'}[c]));

  let hello = null;
  let lastFrameAt = 0;
  let frames = 0;
  let reconnects = 0;
  let lastPosition = null;
  let lastTensions = null;
  let poseChanges = 0;
  let tensionChanges = 0;

  // ---- token: from the URL fragment (#token=...) or typed; never sent but with a command ----
  const tokenInput = $('token');
  const fromHash = new URLSearchParams(location.hash.replace(/^#/, '')).get('token');
  if (fromHash) sessionStorage.setItem('cdhd-monitor-token', fromHash);
  tokenInput.value = sessionStorage.getItem('cdhd-monitor-token') || '';
  tokenInput.addEventListener('change',
      () => sessionStorage.setItem('cdhd-monitor-token', tokenInput.value));

  document.querySelectorAll('button[data-cmd]').forEach((b) => {
    b.addEventListener('click', async () => {
      const command = b.dataset.cmd;
      const out = $('cmd-result');
      out.textContent = command + '…';
      try {
        const r = await fetch('/api/command', {
          method: 'POST',
          headers: {'Content-Type': 'application/json', 'X-CDHD-Token': tokenInput.value},
          body: JSON.stringify({command}),
        });
        const j = await r.json();
        out.textContent = `${command}: ${r.status} ${j.message || ''}`;
        out.className = r.ok ? 'muted' : 'stale';
      } catch (e) {
        out.textContent = `${command}: ${e}`;
        out.className = 'stale';
      }
    });
  });

  // ---- 3D view --------------------------------------------------------------------------
  const view = {ok: false};
  function initScene() {
    const host = $('scene');
    try {
      view.renderer = new THREE.WebGLRenderer({antialias: true, preserveDrawingBuffer: true});
    } catch (e) {
      ds.webgl = '0';
      $('scene-msg').hidden = false;
      $('scene-msg').textContent = '3D view unavailable: ' + e.message;
      return;
    }
    ds.webgl = '1';
    const r = view.renderer;
    r.setPixelRatio(window.devicePixelRatio || 1);
    r.setClearColor(0x0b0d10);
    host.appendChild(r.domElement);
    view.scene = new THREE.Scene();
    view.camera = new THREE.PerspectiveCamera(40, 1, 1, 20000);
    view.camera.up.set(0, 0, 1);
    view.camera.position.set(520, -760, 330);
    view.controls = new THREE.OrbitControls(view.camera, r.domElement);
    view.controls.target.set(0, -40, -10);
    view.controls.update();
    view.scene.add(new THREE.AmbientLight(0xffffff, 0.55));
    const light = new THREE.DirectionalLight(0xffffff, 0.8);
    light.position.set(500, -800, 1200);
    view.scene.add(light);
    const grid = new THREE.GridHelper(700, 14, 0x2a3a4a, 0x1c242c);
    grid.rotation.x = Math.PI / 2;
    grid.position.z = -320;
    view.scene.add(grid);
    view.ok = true;
    const resize = () => {
      const w = host.clientWidth, h = host.clientHeight;
      r.setSize(w, h);
      view.camera.aspect = w / Math.max(h, 1);
      view.camera.updateProjectionMatrix();
      view.dirty = true;
    };
    window.addEventListener('resize', resize);
    resize();
    // Rendered by draw() at most every SCENE_EVERY_MS when something changed, and when the
    // camera is moved.
    view.controls.addEventListener('change', () => {
      view.dirty = true;
      r.render(view.scene, view.camera);
    });
    view.dirty = true;
  }

  const UP = new THREE.Vector3(0, 1, 0);
  function placeCylinder(mesh, a, b) {
    const d = new THREE.Vector3().subVectors(b, a);
    const len = d.length();
    mesh.visible = len > 1e-6;
    if (!mesh.visible) return;
    mesh.position.copy(a).addScaledVector(d, 0.5);
    mesh.quaternion.setFromUnitVectors(UP, d.divideScalar(len));
    mesh.scale.set(1, len, 1);
  }
  const mm = (p) => new THREE.Vector3(p[0] * 1000, p[1] * 1000, p[2] * 1000);

  function tensionColour(t, tmin, tmax) {
    const u = Math.min(1, Math.max(0, (t - tmin) / Math.max(tmax - tmin, 1e-9)));
    const c = new THREE.Color();
    c.setHSL((1 - u) * 0.62, 0.95, 0.5);  // blue (slack) -> green -> red (saturated)
    return c;
  }

  function buildDevice(g) {
    if (!view.ok) return;
    if (view.device) view.scene.remove(view.device);
    const group = new THREE.Group();
    view.device = group;
    // the frame box
    const min = mm(g.frame.min), max = mm(g.frame.max);
    const box = new THREE.Box3(min, max);
    group.add(new THREE.Box3Helper(box, 0x3a4656));
    // anchors
    view.anchors = g.anchors.map(mm);
    const anchorGeo = new THREE.SphereBufferGeometry(8, 12, 8);
    const anchorMat = new THREE.MeshPhongMaterial({color: 0x8899aa});
    for (const a of view.anchors) {
      const s = new THREE.Mesh(anchorGeo, anchorMat);
      s.position.copy(a);
      group.add(s);
    }
    // cables as thin cylinders, one material each (coloured by tension)
    view.cables = g.cables.map((c) => {
      const geo = new THREE.CylinderBufferGeometry(c.active ? 2.2 : 1.2, c.active ? 2.2 : 1.2, 1, 8);
      const mat = new THREE.MeshPhongMaterial({color: 0x888888});
      const m = new THREE.Mesh(geo, mat);
      m.userData = c;
      m.visible = false;
      group.add(m);
      return m;
    });
    // handle, finger rings, platform nodes
    view.handle = new THREE.Mesh(new THREE.CylinderBufferGeometry(9, 9, 1, 20),
                                 new THREE.MeshPhongMaterial({color: 0xd0d4da}));
    group.add(view.handle);
    view.rings = [0, 1].map(() => {
      const m = new THREE.Mesh(new THREE.TorusBufferGeometry(13, 3, 10, 28),
                               new THREE.MeshPhongMaterial({color: 0xf2c14e}));
      group.add(m);
      return m;
    });
    const nodeGeo = new THREE.SphereBufferGeometry(4, 10, 8);
    view.nodes = [0, 1].map(() => {
      const m = new THREE.Mesh(nodeGeo, new THREE.MeshPhongMaterial({color: 0x9fa8b3}));
      group.add(m);
      return m;
    });
    // wrench arrows
    view.force = new THREE.ArrowHelper(new THREE.Vector3(1, 0, 0), new THREE.Vector3(), 1, 0xffd400, 18, 9);
    view.moment = new THREE.ArrowHelper(new THREE.Vector3(1, 0, 0), new THREE.Vector3(), 1, 0xff40ff, 18, 9);
    group.add(view.force, view.moment);
    view.sourceArrows = {};
    view.contacts = new THREE.Group();
    group.add(view.contacts);
    view.scene.add(group);
    const c = mm(g.centre);
    view.controls.target.copy(c);
    view.camera.position.copy(c).add(new THREE.Vector3(640, -930, 400));
    view.controls.update();
  }

  function setArrow(arrow, origin, vecMm) {
    const len = vecMm.length();
    arrow.visible = len > 0.5;
    if (!arrow.visible) return;
    arrow.position.copy(origin);
    arrow.setDirection(vecMm.clone().divideScalar(len));
    arrow.setLength(len, Math.min(18, 0.3 * len + 4), Math.min(9, 0.15 * len + 2));
  }

  function pointOf(name, C) {
    return name[0] === 'Q' ? view.anchors[Number(name.slice(1)) - 1] : C[Number(name.slice(1)) - 1];
  }

  function updateScene(f) {
    if (!view.ok || !view.device || !hello || !hello.geometry) return;
    view.dirty = true;
    const g = hello.geometry;
    const pts = f.points;
    ds.pointsOk = pts && pts.ok ? '1' : '0';
    if (!pts || !pts.ok) return;
    const C = pts.C.map(mm);
    const st = f.status;
    const showPassive = $('show-passive').checked;
    view.cables.forEach((m, i) => {
      const c = m.userData;
      placeCylinder(m, pointOf(c.from, C), pointOf(c.to, C));
      if (!c.active && !showPassive) m.visible = false;
      if (st && st.tensions_n) {
        m.material.color.copy(tensionColour(st.tensions_n[i], g.t_min, g.t_max));
        // a cable that touched a bound within the frame's window stands out
        const lo = st.tensions_min_n ? st.tensions_min_n[i] : st.tensions_n[i];
        const hi = st.tensions_max_n ? st.tensions_max_n[i] : st.tensions_n[i];
        const span = g.t_max - g.t_min;
        const atBound = lo <= g.t_min + 0.005 * span || hi >= g.t_max - 0.005 * span;
        m.material.emissive.setHex(atBound ? 0x553300 : 0x000000);
      }
    });
    placeCylinder(view.handle, C[0], C[1]);
    const axis = new THREE.Vector3(...pts.axes[2]);
    [2, 3].forEach((k, j) => {
      view.rings[j].position.copy(C[k]);
      view.rings[j].quaternion.setFromUnitVectors(new THREE.Vector3(0, 0, 1), axis);
    });
    view.nodes[0].position.copy(C[4]);
    view.nodes[1].position.copy(C[5]);
    const centre = mm(f.pose.position_m);
    if (st && st.wrench) {
      const w = st.wrench;
      setArrow(view.force, centre, new THREE.Vector3(...w.force_n).multiplyScalar(FORCE_MM_PER_N));
      setArrow(view.moment, centre, new THREE.Vector3(...w.moment_nm).multiplyScalar(MOMENT_MM_PER_NM));
    }
    // per-source commanded forces (servo_cf), thin arrows in the source colours
    (f.forces || []).forEach((s, i) => {
      let a = view.sourceArrows[s.source_id];
      if (!a) {
        a = new THREE.ArrowHelper(new THREE.Vector3(1, 0, 0), new THREE.Vector3(), 1,
                                  new THREE.Color(SOURCE_COLOURS[i % SOURCE_COLOURS.length]), 10, 5);
        view.sourceArrows[s.source_id] = a;
        view.device.add(a);
      }
      setArrow(a, centre, new THREE.Vector3(...s.force_n).multiplyScalar(FORCE_MM_PER_N));
      if (!s.fresh) a.visible = false;
    });
    // contacts: points with normals
    const group = view.contacts;
    while (group.children.length) group.remove(group.children[0]);
    for (const env of f.contacts || []) {
      if (!env.fresh) continue;
      for (const c of env.contacts) {
        const p = mm(c.point_m);
        const dot = new THREE.Mesh(new THREE.SphereBufferGeometry(5, 8, 6),
                                   new THREE.MeshBasicMaterial({color: 0xff5252}));
        dot.position.copy(p);
        group.add(dot);
        const n = new THREE.Vector3(...c.normal);
        if (n.length() > 1e-9) {
          group.add(new THREE.ArrowHelper(n.normalize(), p, 40, 0xff8a80, 10, 5));
        }
      }
    }
  }

  // workspace boundary (fetched once it is computed)
  let workspaceMesh = null;
  async function loadWorkspace() {
    try {
      const r = await fetch('/api/workspace');
      const w = await r.json();
      ds.workspace = w.status;
      $('ws-status').textContent = w.status === 'ready' ?
          `(${fmt(w.volume_m3 * 1e3, 2)} L, ±15°, ρ 20–35°)` : `(${w.status}${w.message ? ': ' + w.message : ''})`;
      if (w.status === 'computing') {
        setTimeout(loadWorkspace, 1000);
        return;
      }
      if (w.status !== 'ready' || !view.ok) return;
      const pos = new Float32Array(w.vertices.length * 3);
      w.vertices.forEach((v, i) => { pos.set([v[0] * 1000, v[1] * 1000, v[2] * 1000], 3 * i); });
      const geo = new THREE.BufferGeometry();
      geo.setAttribute('position', new THREE.BufferAttribute(pos, 3));
      geo.setIndex(w.triangles.flat());
      geo.computeVertexNormals();
      workspaceMesh = new THREE.Mesh(geo, new THREE.MeshPhongMaterial({
        color: 0x3fa7ff, transparent: true, opacity: 0.16, side: THREE.DoubleSide, depthWrite: false}));
      workspaceMesh.add(new THREE.LineSegments(new THREE.WireframeGeometry(geo),
          new THREE.LineBasicMaterial({color: 0x3fa7ff, transparent: true, opacity: 0.18})));
      workspaceMesh.visible = $('show-workspace').checked;
      view.scene.add(workspaceMesh);
      view.dirty = true;
      ds.workspace = 'shown';
    } catch (e) {
      ds.workspace = 'error';
      setTimeout(loadWorkspace, 2000);
    }
  }
  $('show-workspace').addEventListener('change', (e) => {
    if (workspaceMesh) workspaceMesh.visible = e.target.checked;
    view.dirty = true;
  });
  if (new URLSearchParams(location.search).get('workspace') === '1') $('show-workspace').checked = true;

  // ---- plots ------------------------------------------------------------------------------
  const charts = {};
  Chart.defaults.color = '#aab4c0';
  Chart.defaults.borderColor = '#2a2f36';
  Chart.defaults.font.size = 10;
  function makeChart(id, title, yTitle, y2Title) {
    const scales = {
      x: {type: 'linear', title: {display: false}, ticks: {maxTicksLimit: 6,
          callback: (v) => Number(v).toFixed(0) + ' s'}},
      y: {title: {display: true, text: yTitle}},
    };
    if (y2Title) scales.y2 = {position: 'right', title: {display: true, text: y2Title},
                              grid: {drawOnChartArea: false}};
    charts[id] = new Chart($(id), {
      type: 'line',
      data: {datasets: []},
      options: {
        animation: false, responsive: true, maintainAspectRatio: false, parsing: false,
        normalized: true, spanGaps: false, events: [],
        elements: {point: {radius: 0}, line: {borderWidth: 1.3, tension: 0}},
        plugins: {title: {display: true, text: title},
                  legend: {labels: {boxWidth: 10, filter: (item) => !/ (min|max)$/.test(item.text)}},
                  tooltip: {enabled: false}},
        scales,
      },
    });
    charts[id].$series = {};
    return charts[id];
  }
  // A series is a line (last value) and optionally a min-max band (two datasets, filled).
  function series(chart, key, label, colour, opts = {}) {
    if (chart.$series[key]) return chart.$series[key];
    const axis = opts.axis || 'y';
    const s = {};
    if (opts.band) {
      s.lo = {label: label + ' min', data: [], borderWidth: 0, yAxisID: axis, pointRadius: 0};
      s.hi = {label: label + ' max', data: [], borderWidth: 0, yAxisID: axis, pointRadius: 0,
              backgroundColor: colour + '44', fill: '-1'};
      chart.data.datasets.push(s.lo, s.hi);
    }
    s.line = {label, data: [], borderColor: colour, backgroundColor: colour, yAxisID: axis,
              borderDash: opts.dash || []};
    chart.data.datasets.push(s.line);
    chart.$series[key] = s;
    return s;
  }
  // Frames arrive at 30-60 Hz; the plots get one point per PLOT_PERIOD_S per series: the
  // frames of that period merged (min of the minima, max of the maxima, the last value), so
  // the extremes survive this second decimation too.
  const pending = new Map();
  function pushPoint(chart, key, label, colour, t, v, lo, hi, opts = {}) {
    const id = chart.canvas.id + '/' + key;
    let p = pending.get(id);
    if (!p) {
      p = {chart, key, label, colour, opts, t0: t, v: null, lo: null, hi: null};
      pending.set(id, p);
    }
    const l = lo === undefined || lo === null ? v : lo;
    const h = hi === undefined || hi === null ? v : hi;
    p.t = t;
    p.v = v;
    if (l !== null && l !== undefined && (p.lo === null || l < p.lo)) p.lo = l;
    if (h !== null && h !== undefined && (p.hi === null || h > p.hi)) p.hi = h;
  }
  function flushPoints(t, force) {
    for (const [id, p] of pending) {
      if (!force && t - p.t0 < PLOT_PERIOD_S) continue;
      const s = series(p.chart, p.key, p.label, p.colour, p.opts);
      s.line.data.push({x: p.t, y: p.v});
      if (s.lo) {
        s.lo.data.push({x: p.t, y: p.lo});
        s.hi.data.push({x: p.t, y: p.hi});
      }
      pending.delete(id);
    }
  }
  function trim(chart, t) {
    for (const d of chart.data.datasets) {
      while (d.data.length && d.data[0].x < t - WINDOW_S) d.data.shift();
    }
    chart.options.scales.x.min = t - WINDOW_S;
    chart.options.scales.x.max = t;
  }
  function initCharts() {
    makeChart('ch-pose', 'Position (mm) and ρ (deg), min–max per frame', 'mm', 'ρ deg');
    makeChart('ch-force', 'Force per source |F| (N) and fade weight', 'N', 'weight');
    makeChart('ch-rtt', 'Round trip per source, last 1 s (µs)', 'µs');
    makeChart('ch-jitter', 'Loop period jitter since start (µs)', 'µs');
    makeChart('ch-tension', 'Cable tensions: min and max over the 18 (N)', 'N');
    makeChart('ch-wrench', 'Rendered |F| (N) and force scale', 'N', 'scale');
    charts['ch-force'].options.scales.y2.min = 0;
    charts['ch-force'].options.scales.y2.max = 1.05;
    charts['ch-wrench'].options.scales.y2.min = 0;
    charts['ch-wrench'].options.scales.y2.max = 1.05;
    ds.charts = '1';
  }

  function plotFrame(f) {
    const t = f.t;
    const p = f.pose;
    if (p.seen && p.samples > 0) {
      const c = ['#ef5350', '#66bb6a', '#42a5f5'];
      ['x', 'y', 'z'].forEach((n, i) => pushPoint(charts['ch-pose'], n, n, c[i], t,
          p.position_m[i] * 1000, p.min.position_m[i] * 1000, p.max.position_m[i] * 1000, {band: true}));
      pushPoint(charts['ch-pose'], 'rho', 'ρ', '#ffca28', t, p.grasp_rad * 180 / Math.PI,
                p.min.grasp_rad * 180 / Math.PI, p.max.grasp_rad * 180 / Math.PI, {band: true, axis: 'y2'});
    }
    (f.forces || []).forEach((s, i) => {
      const col = SOURCE_COLOURS[i % SOURCE_COLOURS.length];
      const n = s.force_norm_n, id = s.source_id;
      if (n.n > 0) pushPoint(charts['ch-force'], 'f' + id, `source ${id} |F|`, col, t, n.last, n.min, n.max, {band: true});
      else pushPoint(charts['ch-force'], 'f' + id, `source ${id} |F|`, col, t, null);
    });
    const st = f.status;
    if (st.seen && st.samples > 0) {
      (st.sources || []).forEach((s, i) => {
        const col = SOURCE_COLOURS[i % SOURCE_COLOURS.length];
        const w = s.weight_window || {}, id = s.source_id;
        pushPoint(charts['ch-force'], 'w' + id, `source ${id} weight`, col, t, s.weight,
                  w.min, w.max, {axis: 'y2', dash: [4, 3]});
        const r = s.round_trip_1s_us || {};
        pushPoint(charts['ch-rtt'], 'p50' + id, `source ${id} p50`, col, t, r.p50);
        pushPoint(charts['ch-rtt'], 'p99' + id, `source ${id} p99`, col, t, r.p99, undefined, undefined, {dash: [4, 3]});
      });
      const tm = st.timing;
      pushPoint(charts['ch-jitter'], 'p50', 'p50', '#66bb6a', t, tm.period_jitter_p50_us);
      pushPoint(charts['ch-jitter'], 'p99', 'p99', '#ffca28', t, tm.period_jitter_p99_us);
      pushPoint(charts['ch-jitter'], 'max', 'max', '#ef5350', t, tm.period_jitter_max_us);
      pushPoint(charts['ch-tension'], 'min', 'min over cables', '#42a5f5', t, st.tension_min_n.last,
                st.tension_min_n.min, st.tension_min_n.max, {band: true});
      pushPoint(charts['ch-tension'], 'max', 'max over cables', '#ef5350', t, st.tension_max_n.last,
                st.tension_max_n.min, st.tension_max_n.max, {band: true});
      if (hello && hello.geometry) {
        pushPoint(charts['ch-tension'], 'tmin', 't_min', '#8888aa', t, hello.geometry.t_min, undefined, undefined, {dash: [2, 3]});
        pushPoint(charts['ch-tension'], 'tmax', 't_max', '#aa8888', t, hello.geometry.t_max, undefined, undefined, {dash: [2, 3]});
      }
      const w = st.wrench.force_n, q = st.requested.force_n;
      pushPoint(charts['ch-wrench'], 'rendered', 'rendered |F|', '#ffd400', t, Math.hypot(...w));
      pushPoint(charts['ch-wrench'], 'requested', 'requested |F|', '#90a4ae', t, Math.hypot(...q), undefined, undefined, {dash: [4, 3]});
      pushPoint(charts['ch-wrench'], 'scale', 'scale s', '#4fc3f7', t, st.force_scale, undefined, undefined, {axis: 'y2'});
    }
    flushPoints(t, false);
    for (const c of Object.values(charts)) trim(c, t);
  }
  let lastChartDraw = 0, nextChart = -1;

  // ---- panels -----------------------------------------------------------------------------
  function setState(os) {
    const el = $('op-state');
    if (!os.seen) {
      el.className = 'op-state st-unknown';
      el.textContent = 'no operating_state';
      ds.state = '';
      return;
    }
    el.className = 'op-state st-' + os.state;
    el.textContent = os.state;
    $('op-reason').textContent = os.reason && os.reason !== os.reason_code ?
        `${os.reason_code}: ${os.reason}` : os.reason_code;
    $('homed').textContent = os.homed ? 'homed' : 'not homed';
    $('homed').className = os.homed ? 'flag' : 'flag stale';
    ds.state = os.state;
    ds.reason = os.reason_code;
    ds.homed = os.homed ? '1' : '0';
    ds.faults = os.device_faults;
  }

  function addHistory(entries) {
    const ol = $('history');
    for (const e of entries) {
      const li = document.createElement('li');
      li.className = e.state;
      li.textContent = `${fmt(e.t, 1)} s  ${e.state}  ${e.reason_code}` +
          `${e.reason && e.reason !== e.reason_code ? ' (' + e.reason + ')' : ''}` +
          `${e.device_faults ? '  faults 0x' + e.device_faults.toString(16) : ''}${e.homed ? '  homed' : ''}`;
      ol.prepend(li);
    }
    while (ol.children.length > 64) ol.removeChild(ol.lastChild);
  }
  function addCommands(entries) {
    const ol = $('commands');
    for (const c of entries) {
      const li = document.createElement('li');
      li.className = c.accepted ? '' : 'refused';
      li.textContent = `${fmt(c.t, 1)} s  ${c.command} from ${c.remote}: ${c.detail}`;
      ol.prepend(li);
    }
    while (ol.children.length > 64) ol.removeChild(ol.lastChild);
  }

  let lastPanels = 0, lastScene = 0;
  // The sources' modes in the status element on every frame (cheap; the table is not).
  function mirrorSources(f) {
    const st = f.status;
    if (!st.seen) return;
    const ids = [];
    for (const s of st.sources || []) {
      ids.push(s.source_id);
      ds['source' + s.source_id + 'Mode'] = s.mode;
      ds['source' + s.source_id + 'Weight'] = fmt(s.weight, 3);
    }
    ds.sourceIds = ids.join(',');
  }

  function updatePanels(f) {
    setState(f.operating_state);
    const st = f.status;
    const forces = {};
    (f.forces || []).forEach((s) => { forces[s.source_id] = s; });
    const rows = [];
    const ids = [];
    if (st.seen) {
      for (const s of st.sources || []) {
        const id = s.source_id;
        ids.push(id);
        ds['source' + id + 'Mode'] = s.mode;
        ds['source' + id + 'Weight'] = fmt(s.weight, 3);
        const r = s.round_trip_1s_us || {};
        const fc = forces[id];
        const fn = fc ? fmt(Math.hypot(...fc.force_n), 2) + (fc.fresh ? '' : ' (silent)') : '–';
        rows.push(`<tr><td>${id}</td><td class="mode-${esc(s.mode)}">${esc(s.mode)}</td>` +
            `<td>${fmt(s.weight, 2)}</td><td>${fn}</td><td>${fmt(r.p50, 0)} / ${fmt(r.p99, 0)}</td>` +
            `<td>${s.received}</td><td>${s.accepted}</td><td>${s.rejected}</td><td>${s.lost}</td>` +
            `<td>${s.deadline_missed}</td><td>${s.writer_restarts}</td></tr>`);
      }
    }
    ds.sourceIds = ids.join(',');
    $('sources').tBodies[0].innerHTML = rows.join('') ||
        '<tr><td colspan="11" class="muted">no status from the master yet</td></tr>';
    if (st.seen) {
      const tm = st.timing, c = st.counters;
      $('loop').innerHTML =
          `${fmt(tm.rate_hz, 0)} Hz, cycles ${tm.cycles}, overruns ${tm.overruns}, skipped ${tm.skipped_periods}<br>` +
          `jitter p50 ${fmt(tm.period_jitter_p50_us)} / p99 ${fmt(tm.period_jitter_p99_us)} / max ${fmt(tm.period_jitter_max_us)} µs, ` +
          `cycle max ${fmt(tm.cycle_time_max_us)} µs<br>` +
          `scale ${fmt(st.force_scale, 3)}, DPK ${st.dpk_iterations} it. (${fmt(st.dpk_residual_m * 1e6, 2)} µm), ` +
          `tensions ${fmt(st.tension_min_n.min, 2)}–${fmt(st.tension_max_n.max, 2)} N<br>` +
          `rejected ${c.rejected_samples}, deadline misses ${c.deadline_misses}, scaled ${c.scaled_cycles}, ` +
          `DPK cold ${c.dpk_cold} / failed ${c.dpk_failures}, encoder faults ${c.encoder_faults}, ` +
          `device faults ${c.device_faults}, stalls ${c.stalls}, commands ${c.commands} (refused ${c.commands_refused})` +
          (st.fresh ? '' : '<br><span class="stale">status stale</span>');
    }
    const nrows = (f.nodes || []).map((n) => {
      if (!n.seen) return `<tr><td>${esc(n.name)}</td><td colspan="5" class="muted">not seen</td></tr>`;
      return `<tr><td class="${n.fresh ? '' : 'stale'}">${esc(n.name)}${n.fresh ? '' : ' (silent)'}</td>` +
          `<td>${esc(n.kind)}</td><td>${esc(n.state)}</td><td>${esc(n.flag_names.join(' '))}</td>` +
          `<td>${fmt(n.round_trip_p50_us, 0)} / ${fmt(n.round_trip_p99_us, 0)}</td>` +
          `<td class="reason">${esc(n.reason)}</td></tr>`;
    });
    $('nodes').tBodies[0].innerHTML = nrows.join('');
    (f.nodes || []).forEach((n) => {
      const key = 'node' + n.name.replace(/[^A-Za-z0-9]/g, '');
      ds[key + 'State'] = n.seen ? n.state : '';
      ds[key + 'Flags'] = n.seen ? n.flag_names.join(' ') : '';
    });
    $('contacts').textContent = (f.contacts || []).map((e) =>
        `${e.env}/contacts: ${e.seen ? (e.fresh ? e.contacts.length + ' contacts' : 'silent') : 'not seen'}`).join(', ');
    ds.contacts = (f.contacts || []).reduce((n, e) => n + (e.fresh ? e.contacts.length : 0), 0);
    const m = f.monitor;
    const drops = Object.entries(m.dropped).map(([k, v]) => `${k} ${v}`).join(', ');
    const rej = Object.entries(m.rejected).map(([k, v]) => `${k} ${v}`).join(', ');
    $('monitor-health').textContent = `monitor: ${m.clients} page(s)` +
        (drops ? `, dropped ${drops}` : '') + (rej ? `, rejected ${rej}` : '');
    const p = f.pose;
    $('pose-readout').textContent = p.seen ?
        `x ${fmt(p.position_m[0] * 1000)} y ${fmt(p.position_m[1] * 1000)} z ${fmt(p.position_m[2] * 1000)} mm  ` +
        `ρ ${fmt(p.grasp_rad * 180 / Math.PI)}°${p.fresh ? '' : '  (pose stale)'}` : 'no pose';
    $('clock').textContent = `t ${fmt(f.t, 1)} s  frame ${f.seq}`;
  }

  // ---- the stream -------------------------------------------------------------------------
  function setConnected(live, text) {
    const c = $('conn');
    c.className = 'conn ' + (live ? 'conn-live' : 'conn-lost');
    c.textContent = text;
    $('lost-banner').hidden = live;
    ds.connected = live ? '1' : '0';
  }

  function onHello(h) {
    hello = h;
    ds.hello = '1';
    $('device-name').textContent = `${h.device} (id ${h.device_id})`;
    if (h.geometry) buildDevice(h.geometry);
    $('history').innerHTML = '';
    $('commands').innerHTML = '';
    addHistory(h.history);
    addCommands(h.commands);
  }

  function onFrame(f) {
    frames += 1;
    lastFrameAt = performance.now();
    if (ds.connected !== '1') setConnected(true, 'live');
    ds.frames = frames;
    ds.seq = f.seq;
    const p = f.pose;
    if (p.seen) {
      const pos = p.position_m.join(',');
      if (lastPosition !== null && pos !== lastPosition) poseChanges += 1;
      lastPosition = pos;
      ds.poseSeq = p.seq;
      ds.poseX = p.position_m[0];
      ds.poseY = p.position_m[1];
      ds.poseZ = p.position_m[2];
      ds.poseFresh = p.fresh ? '1' : '0';
      ds.poseChanges = poseChanges;
    }
    if (f.status.seen && f.status.tensions_n) {
      const t = f.status.tensions_n.join(',');
      if (lastTensions !== null && t !== lastTensions) tensionChanges += 1;
      lastTensions = t;
      ds.tensionChanges = tensionChanges;
      ds.tensionMin = Math.min(...f.status.tensions_n);
      ds.tensionMax = Math.max(...f.status.tensions_n);
    }
    // Every frame goes into the plots (its min/max window) and the logs; the DOM, the 3D
    // view and the charts are redrawn from the newest frame by draw(), at their own lower
    // rates, so a slow machine shows older pictures but never falls behind the stream.
    addHistory(f.history_new || []);
    addCommands(f.commands_new || []);
    setState(f.operating_state);
    mirrorSources(f);
    plotFrame(f);
    latest = f;
  }

  let latest = null, drawn = null;
  const cost = {};
  function timed(name, fn) {
    const t = performance.now();
    fn();
    const dt = performance.now() - t;
    cost[name] = cost[name] === undefined ? dt : 0.8 * cost[name] + 0.2 * dt;
    ds['cost' + name] = cost[name].toFixed(1);  // ms, smoothed: the page's own load
  }
  function draw() {
    requestAnimationFrame(draw);
    if (latest === null || latest === drawn) return;
    drawn = latest;
    const now = performance.now();
    if (now - lastPanels >= PANEL_EVERY_MS) {
      lastPanels = now;
      timed('Panels', () => updatePanels(drawn));
    }
    if (now - lastScene >= SCENE_EVERY_MS) {
      lastScene = now;
      timed('Scene', () => {
        updateScene(drawn);
        if (view.ok && view.dirty) {
          view.dirty = false;
          view.renderer.render(view.scene, view.camera);
        }
      });
    }
    // One chart at a time, round robin: each is redrawn every CHART_EVERY_MS and no single
    // task blocks the page for long.
    const list = Object.values(charts);
    if (list.length && now - lastChartDraw >= CHART_EVERY_MS / list.length) {
      lastChartDraw = now;
      nextChart = (nextChart + 1) % list.length;
      timed('Chart', () => list[nextChart].update('none'));
    }
  }

  let source = null;
  function connect() {
    source = new EventSource('/api/events');
    source.addEventListener('hello', (e) => onHello(JSON.parse(e.data)));
    source.addEventListener('frame', (e) => onFrame(JSON.parse(e.data)));
    source.onopen = () => setConnected(true, 'live');
    source.onerror = () => {
      // EventSource reconnects by itself (retry: 1 s); say so on screen meanwhile.
      reconnects += 1;
      ds.reconnects = reconnects;
      setConnected(false, 'stream lost: reconnecting');
      if (source.readyState === EventSource.CLOSED) {
        setTimeout(connect, 1000);
      }
    };
  }
  // A stream that stays open but delivers nothing (server frozen) is lost too.
  setInterval(() => {
    if (ds.connected === '1' && performance.now() - lastFrameAt > LOST_AFTER_MS) {
      setConnected(false, 'no data: waiting');
    }
  }, 500);

  initScene();
  initCharts();
  loadWorkspace();
  connect();
  requestAnimationFrame(draw);
})();
