// freefloat report page (report/assets/report.js, inlined into every report).
// Reads the figures JSON of the page (#report-data), draws every chart with
// Chart.js and the 3-D replay with three.js, then sets #report-status to
// "ok: ..." (the browser test reads it; window.onerror turns it into "error: ...").
(function () {
  'use strict';
  var data = JSON.parse(document.getElementById('report-data').textContent);
  var root = document.getElementById('report');
  var chartCount = 0;
  var COLORS = ['#1f77b4', '#d62728', '#2ca02c', '#ff7f0e', '#9467bd', '#8c564b', '#e377c2',
                '#17becf'];
  var MAX_POINTS = 4000;

  function el(tag, attrs, text) {
    var e = document.createElement(tag);
    if (attrs) Object.keys(attrs).forEach(function (k) { e.setAttribute(k, attrs[k]); });
    if (text !== undefined && text !== null) e.textContent = text;
    return e;
  }
  function fmt(v, digits) {
    if (v === null || v === undefined || !isFinite(v)) return 'n/a';
    return Number(v).toFixed(digits);
  }
  function section(title, explain) {
    var s = el('section');
    s.appendChild(el('h2', null, title));
    if (explain) s.appendChild(el('p', {'class': 'explain'}, explain));
    root.appendChild(s);
    return s;
  }
  function grid(parent) { var g = el('div', {'class': 'grid'}); parent.appendChild(g); return g; }
  function note(parent, text) { parent.appendChild(el('p', {'class': 'note'}, text)); }

  // Points {x, y} from two arrays, thinned to at most MAX_POINTS.
  function points(xs, ys) {
    var n = Math.min(xs.length, ys.length);
    var stride = Math.max(1, Math.ceil(n / MAX_POINTS));
    var out = [];
    for (var i = 0; i < n; i += stride) {
      if (ys[i] === null || ys[i] === undefined) continue;
      out.push({x: xs[i], y: ys[i]});
    }
    return out;
  }
  function line(label, pts, color, extra) {
    var d = {label: label, data: pts, borderColor: color, backgroundColor: color,
             borderWidth: 1.5, pointRadius: 0, fill: false, tension: 0};
    if (extra) Object.keys(extra).forEach(function (k) { d[k] = extra[k]; });
    return d;
  }
  // A threshold drawn as a shaded band from 0 to the value (the capture range).
  function band(label, x0, x1, value, color) {
    return line(label, [{x: x0, y: value}, {x: x1, y: value}], color,
                {fill: 'origin', backgroundColor: color.replace('1)', '0.15)'), borderDash: [6, 4],
                 borderWidth: 1});
  }
  function chart(parent, title, type, datasets, xLabel, yLabel, yOptions) {
    var box = el('div');
    box.appendChild(el('div', {'class': 'chart-title'}, title));
    var holder = el('div', {'class': 'chart'});
    var canvas = el('canvas');
    holder.appendChild(canvas);
    box.appendChild(holder);
    parent.appendChild(box);
    var y = {title: {display: true, text: yLabel}};
    if (yOptions) Object.keys(yOptions).forEach(function (k) { y[k] = yOptions[k]; });
    new Chart(canvas, {
      type: type,
      data: {datasets: datasets},
      options: {
        animation: false, responsive: true, maintainAspectRatio: false, parsing: false,
        normalized: true,
        interaction: {mode: 'nearest', intersect: false},
        scales: {x: {type: 'linear', title: {display: true, text: xLabel}}, y: y},
        plugins: {legend: {labels: {boxWidth: 12, font: {size: 11}}}}
      }
    });
    chartCount += 1;
    return box;
  }

  // ---- Summary -----------------------------------------------------------
  function summarySection() {
    var s = section('Summary', 'Spec §6 metrics of the evaluated snapshot on the fixed, seeded ' +
        'evaluation suite (the policy acts without exploration noise). Success: d < d0' +
        (data.scenario.success_needs_orientation ? ' and ϑ < ϑ0' : '') +
        ' at the end of the episode; capture + avoid: success and no obstacle contact.');
    var e = data.evaluation || {};
    var snap = data.snapshot || {};
    var rows = [
      ['scenario', data.scenario.name + ' (model ' + data.scenario.model + ', noise ' +
          data.scenario.noise + ', p_j ' + data.scenario.p_j + ')'],
      ['snapshot', 'policy ' + snap.version + ' after ' + snap.env_steps + ' env steps, ' +
          snap.training_step + ' updates' + (snap.run_id ? ', run ' + snap.run_id : '')],
      ['suite', data.suite.episodes + ' episodes, seed ' + data.suite.seed],
      ['success', fmt(100 * e.success_rate, 1) + ' %'],
      ['capture + avoid', fmt(100 * e.capture_avoid_rate, 1) + ' %'],
      ['min d (mean over episodes)', fmt(e.min_d_mean, 4) + ' m (d0 = ' +
          fmt(data.scenario.d0, 3) + ' m)'],
      ['min ϑ (mean over episodes)', fmt(e.min_theta_deg_mean, 2) + '° (ϑ0 = ' +
          fmt(data.scenario.theta0_deg, 1) + '°)'],
      ['final d (mean)', fmt(e.final_d_mean, 4) + ' m'],
      ['return (mean)', fmt(e.return_mean, 2)],
      ['Σφ̇² over the episode (mean)', fmt(e.joint_rate_sq_mean, 1) + ' rad²/s²'],
      ['episodes cut by a physics divergence', (e.diverged_episodes || 0) + ' of ' +
          data.suite.episodes + (e.diverged_episodes ? ' (their figures are not the policy\'s result)' : '')],
      ['time to capture (mean, successes)', e.time_to_capture_mean >= 0 ?
          fmt(e.time_to_capture_mean, 2) + ' s' : 'no successful episode']
    ];
    if (data.run_dir) rows.push(['run directory', data.run_dir]);
    var t = el('table');
    rows.forEach(function (r) {
      var tr = el('tr');
      tr.appendChild(el('th', null, r[0]));
      tr.appendChild(el('td', null, r[1]));
      t.appendChild(tr);
    });
    s.appendChild(t);
    if (data.messages && data.messages.length) {
      s.appendChild(el('h2', null, 'Notes on the inputs'));
      var ul = el('ul', {'class': 'messages'});
      data.messages.forEach(function (m) { ul.appendChild(el('li', null, m)); });
      s.appendChild(ul);
    }
  }

  // ---- 3-D replay --------------------------------------------------------
  function replaySection() {
    var tr = data.trace;
    var s = section('3-D replay of evaluation episode ' + tr.episode_index,
        'Grey cube: the base; blue cylinders: the links (red while a link is too close to the ' +
        'obstacle or to another link); green sphere and axes: the target pose; small axes: the ' +
        'end-effector; red sphere: the obstacle; yellow: the approach cone (eq. 4.49' +
        (tr.cone.penalised ? ', penalised' : ', drawn for reference, not penalised') +
        '); white line: the end-effector path. Drag to orbit, wheel to zoom, slider to scrub.');
    var canvas = el('canvas', {id: 'replay-view'});
    s.appendChild(canvas);
    var controls = el('div', {'class': 'controls'});
    var play = el('button', {type: 'button'}, 'Play');
    var slider = el('input', {type: 'range', min: '0', max: String(tr.time.length - 1), value: '0',
                              step: '1', id: 'replay-slider'});
    var speed = el('select');
    ['0.25', '0.5', '1', '2', '4'].forEach(function (v) {
      var o = el('option', {value: v}, v + 'x');
      if (v === '1') o.selected = true;
      speed.appendChild(o);
    });
    var label = el('span', {id: 'replay-label'});
    controls.appendChild(play);
    controls.appendChild(slider);
    controls.appendChild(speed);
    controls.appendChild(label);
    s.appendChild(controls);

    var renderer;
    try {
      renderer = new THREE.WebGLRenderer({canvas: canvas, antialias: true,
                                          preserveDrawingBuffer: true});
    } catch (err) {
      canvas.style.display = 'none';
      controls.style.display = 'none';
      note(s, 'The 3-D replay needs WebGL, which this browser did not provide (' + err.message +
           '). The time plots below show the same episode.');
      return 'unavailable (' + err.message + ')';
    }
    var width = canvas.clientWidth || 800;
    var height = canvas.clientHeight || 460;
    renderer.setPixelRatio(window.devicePixelRatio || 1);
    renderer.setSize(width, height, false);
    var scene = new THREE.Scene();
    scene.background = new THREE.Color(0x0e1621);
    var camera = new THREE.PerspectiveCamera(40, width / height, 0.05, 100);
    camera.up.set(0, 0, 1);  // the simulation's inertial frame is z-up (spec §1)
    scene.add(new THREE.AmbientLight(0xffffff, 0.45));
    var sun = new THREE.DirectionalLight(0xffffff, 0.8);
    sun.position.set(3, -4, 6);
    scene.add(sun);
    var gridHelper = new THREE.GridHelper(6, 12, 0x3a4a5c, 0x24313f);
    gridHelper.rotation.x = Math.PI / 2;  // GridHelper lies in x-z; the floor here is x-y
    gridHelper.position.z = -tr.base_size / 2;
    scene.add(gridHelper);
    scene.add(new THREE.AxesHelper(0.5));

    function v3(a) { return new THREE.Vector3(a[0], a[1], a[2]); }
    function q4(a) { return new THREE.Quaternion(a[1], a[2], a[3], a[0]); }  // [w,x,y,z] -> three

    var base = new THREE.Mesh(new THREE.BoxGeometry(tr.base_size, tr.base_size, tr.base_size),
                              new THREE.MeshLambertMaterial({color: 0x8c99a6}));
    scene.add(base);
    var linkMaterial = new THREE.MeshLambertMaterial({color: 0x4f8fe6});
    var hitMaterial = new THREE.MeshLambertMaterial({color: 0xe64f4f});
    var links = [];
    for (var i = 0; i < tr.links; i++) {
      var r = Math.max(0.02, tr.link_radius[i] || 0.05);
      var m = new THREE.Mesh(new THREE.CylinderGeometry(r, r, 1, 16), linkMaterial);
      scene.add(m);
      links.push(m);
    }
    var ee = new THREE.AxesHelper(0.25);
    scene.add(ee);
    var targetPos = v3(tr.target.position);
    var targetQ = q4(tr.target.orientation);
    var target = new THREE.Mesh(new THREE.SphereGeometry(0.1, 24, 16),  // Table 5.6: radius 0.1 m
        new THREE.MeshLambertMaterial({color: 0x3ccf6e, transparent: true, opacity: 0.55}));
    target.position.copy(targetPos);
    scene.add(target);
    var targetAxes = new THREE.AxesHelper(0.35);
    targetAxes.position.copy(targetPos);
    targetAxes.quaternion.copy(targetQ);
    scene.add(targetAxes);
    if (tr.has_obstacle) {
      var obstacle = new THREE.Mesh(new THREE.SphereGeometry(tr.obstacle_radius, 24, 16),
                                    new THREE.MeshLambertMaterial({color: 0xd9412b}));
      obstacle.position.copy(v3(tr.obstacle));
      scene.add(obstacle);
    }
    // Cone (eq. 4.49): apex at the target, base disc `height` away along the
    // axis (given in the target frame). three's cone has its apex at +y.
    var axis = v3(tr.cone.axis).normalize().applyQuaternion(targetQ);
    var cone = new THREE.Mesh(
        new THREE.ConeGeometry(tr.cone.radius, tr.cone.height, 32, 1, true),
        new THREE.MeshLambertMaterial({color: 0xf2c94c, transparent: true, opacity: 0.3,
                                       side: THREE.DoubleSide, depthWrite: false}));
    cone.position.copy(targetPos.clone().add(axis.clone().multiplyScalar(tr.cone.height / 2)));
    cone.quaternion.setFromUnitVectors(new THREE.Vector3(0, 1, 0), axis.clone().negate());
    scene.add(cone);
    var path = [];
    tr.ee_position.forEach(function (p) { path.push(p[0], p[1], p[2]); });
    var pathGeometry = new THREE.BufferGeometry();
    var pathAttr = new THREE.Float32BufferAttribute(path, 3);
    if (pathGeometry.setAttribute) pathGeometry.setAttribute('position', pathAttr);
    else pathGeometry.addAttribute('position', pathAttr);
    scene.add(new THREE.Line(pathGeometry, new THREE.LineBasicMaterial({color: 0xffffff})));

    // Orbit camera around the midpoint of the base and the target.
    var centre = new THREE.Vector3(0, 0, 0).add(targetPos).multiplyScalar(0.5);
    var orbit = {azimuth: -0.9, elevation: 0.35,
                 distance: Math.max(4, 2.2 * targetPos.length() + 2)};
    function placeCamera() {
      var ce = Math.cos(orbit.elevation);
      camera.position.set(centre.x + orbit.distance * ce * Math.cos(orbit.azimuth),
                          centre.y + orbit.distance * ce * Math.sin(orbit.azimuth),
                          centre.z + orbit.distance * Math.sin(orbit.elevation));
      camera.lookAt(centre);
    }
    var frame = 0;
    var yAxis = new THREE.Vector3(0, 1, 0);
    function show(k) {
      frame = Math.max(0, Math.min(tr.time.length - 1, k));
      base.position.copy(v3(tr.base_position[frame]));
      base.quaternion.copy(q4(tr.base_orientation[frame]));
      var seg = tr.link_segments[frame];
      var hit = tr.obstacle_flag[frame] || tr.self_collision_flag[frame];
      for (var i = 0; i < links.length; i++) {
        var a = new THREE.Vector3(seg[6 * i], seg[6 * i + 1], seg[6 * i + 2]);
        var b = new THREE.Vector3(seg[6 * i + 3], seg[6 * i + 4], seg[6 * i + 5]);
        var dir = b.clone().sub(a);
        var len = Math.max(dir.length(), 1e-6);
        links[i].position.copy(a.clone().add(b).multiplyScalar(0.5));
        links[i].scale.set(1, len, 1);
        links[i].quaternion.setFromUnitVectors(yAxis, dir.multiplyScalar(1 / len));
        links[i].material = hit ? hitMaterial : linkMaterial;
      }
      ee.position.copy(v3(tr.ee_position[frame]));
      ee.quaternion.copy(q4(tr.ee_orientation[frame]));
      slider.value = String(frame);
      label.textContent = 't = ' + fmt(tr.time[frame], 3) + ' s   d = ' + fmt(tr.d[frame], 3) +
          ' m   ϑ = ' + fmt(tr.theta_deg[frame], 1) + '°';
      placeCamera();
      renderer.render(scene, camera);
    }
    var playing = false;
    var last = null;
    var clock = 0;
    function tick(now) {
      if (!playing) return;
      if (last !== null) clock += (now - last) / 1000 * Number(speed.value);
      last = now;
      var k = Math.floor(clock / Math.max(tr.control_dt, 1e-3));
      if (k >= tr.time.length - 1) { playing = false; play.textContent = 'Play'; k = tr.time.length - 1; }
      show(k);
      if (playing) window.requestAnimationFrame(tick);
    }
    play.addEventListener('click', function () {
      playing = !playing;
      play.textContent = playing ? 'Pause' : 'Play';
      if (playing) {
        if (frame >= tr.time.length - 1) frame = 0;
        clock = frame * tr.control_dt;
        last = null;
        window.requestAnimationFrame(tick);
      }
    });
    slider.addEventListener('input', function () {
      playing = false;
      play.textContent = 'Play';
      show(Number(slider.value));
    });
    var drag = null;
    canvas.addEventListener('mousedown', function (e) { drag = {x: e.clientX, y: e.clientY}; });
    window.addEventListener('mouseup', function () { drag = null; });
    window.addEventListener('mousemove', function (e) {
      if (!drag) return;
      orbit.azimuth -= (e.clientX - drag.x) * 0.01;
      orbit.elevation = Math.max(-1.4, Math.min(1.4, orbit.elevation + (e.clientY - drag.y) * 0.01));
      drag = {x: e.clientX, y: e.clientY};
      show(frame);
    });
    canvas.addEventListener('wheel', function (e) {
      e.preventDefault();
      orbit.distance = Math.max(1, Math.min(30, orbit.distance * (e.deltaY > 0 ? 1.1 : 0.9)));
      show(frame);
    }, {passive: false});
    // Open on the last frame: the pose the policy ends in is what success is judged on.
    show(tr.time.length - 1);
    var gl = renderer.getContext();
    if (!gl || gl.isContextLost()) return 'unavailable (context lost)';
    return 'ok';
  }

  // ---- Evaluation-episode time plots --------------------------------------
  function traceSection() {
    var tr = data.trace;
    var t = tr.time;
    var t0 = t[0], t1 = t[t.length - 1];
    var res = tr.result;
    var s = section('Evaluation episode ' + tr.episode_index + ' over time (seed ' + res.seed + ')',
        'The episode shown in the replay: ' + (res.success ? 'a success' : 'not a success') +
        ', final d ' + fmt(res.final_d, 3) + ' m, final ϑ ' + fmt(res.final_theta_deg, 1) +
        '°, min d ' + fmt(res.min_d, 4) + ' m, min ϑ ' + fmt(res.min_theta_deg, 2) +
        '°. Shaded bands: the capture range d < d0, ϑ < ϑ0 (spec §4/§6).');
    var g = grid(s);
    chart(g, 'Position error d(t) (Fig. 5.18, left)', 'line', [
      line('d', points(t, tr.d), COLORS[0]),
      band('d0 = ' + fmt(tr.d0, 2) + ' m', t0, t1, tr.d0, 'rgba(44,160,44,1)')
    ], 't (s)', 'd (m)', {min: 0});
    chart(g, 'Orientation error ϑ(t) (Fig. 5.18, right)' +
          (tr.success_needs_orientation ? '' : ' — not part of success for this scenario'), 'line', [
      line('ϑ', points(t, tr.theta_deg), COLORS[1]),
      band('ϑ0 = ' + fmt(tr.theta0_deg, 1) + '°', t0, t1, tr.theta0_deg, 'rgba(44,160,44,1)')
    ], 't (s)', 'ϑ (deg)', {min: 0});
    var torques = [];
    for (var j = 0; j < tr.joints; j++) {
      torques.push(line('τ' + (j + 1) + ' (±' + tr.torque_limit[j] + ' N·m)',
                        points(t, tr.torque[j]), COLORS[j % COLORS.length], {borderWidth: 1}));
    }
    chart(g, 'Joint torques (Fig. 5.19)', 'line', torques, 't (s)', 'torque (N·m)');
    chart(g, 'Joint-rate square sum Σφ̇² (Fig. 5.23)', 'line', [
      line('Σφ̇² at t', points(t, tr.joint_rate_sq), COLORS[4])
    ], 't (s)', 'Σφ̇² (rad²/s²)', {min: 0});
    chart(g, 'Σφ̇² accumulated over the episode (the p_j term\'s sum)', 'line', [
      line('Σ over steps', points(t, tr.joint_rate_sq_cum), COLORS[5])
    ], 't (s)', 'Σ Σφ̇² (rad²/s²)', {min: 0});
    var bd = data.base_disturbance;
    chart(g, 'Base position disturbance (Fig. 5.27, left)', 'line', [
      line('Δx', points(t, bd.position[0]), COLORS[0]),
      line('Δy', points(t, bd.position[1]), COLORS[2]),
      line('Δz', points(t, bd.position[2]), COLORS[1])
    ], 't (s)', 'base CoM displacement (m)');
    chart(g, 'Base attitude disturbance (Fig. 5.27, right)', 'line', [
      line('roll', points(t, bd.attitude_deg[0]), COLORS[0]),
      line('pitch', points(t, bd.attitude_deg[1]), COLORS[2]),
      line('yaw', points(t, bd.attitude_deg[2]), COLORS[1]),
      line('total rotation angle', points(t, bd.angle_deg), COLORS[4], {borderDash: [4, 3]})
    ], 't (s)', 'attitude change (deg)');
  }

  // ---- Training ------------------------------------------------------------
  function trainingSection() {
    var tr = data.training;
    if (!tr) return;
    var s = section('Training', 'Episode return of every actor episode in the order its ' +
        'experience was collected, with its moving average over ' + tr.window +
        ' episodes (Fig. 5.16 style), and the success rate over training: the moving rate ' +
        'of training episodes (with exploration noise) and the evaluations of the snapshots ' +
        '(no noise, the fixed suite).');
    var g = grid(s);
    var ep = tr.episodes;
    var n = ep['return'].length;
    if (n > 0) {
      var idx = [];
      for (var i = 0; i < n; i++) idx.push(i + 1);
      chart(g, 'Episode return (Fig. 5.16)', 'line', [
        line('return per episode', points(idx, ep['return']), 'rgba(31,119,180,0.35)',
             {borderWidth: 1}),
        line('moving average (' + tr.window + ')', points(idx, tr.return_moving_average),
             '#d62728', {borderWidth: 2})
      ], 'episode', 'return');
    } else if (tr.progress.env_steps.length > 0) {
      chart(g, 'Mean training return (learner progress lines)', 'line', [
        line('mean return of recent episodes', points(tr.progress.env_steps,
             tr.progress.train_return_mean), '#d62728')
      ], 'env steps', 'return');
    } else {
      note(g, 'No training episodes recorded (see the notes above).');
    }
    var success = [];
    if (n > 0) {
      success.push(line('training, moving ' + tr.window + ' episodes',
          points(ep.env_steps, tr.success_rate_moving.map(function (v) { return 100 * v; })),
          COLORS[0]));
    } else if (tr.progress.env_steps.length > 0) {
      success.push(line('training (learner, last 100 episodes)',
          points(tr.progress.env_steps, tr.progress.train_success_rate.map(function (v) {
            return v === null ? null : 100 * v; })), COLORS[0]));
    }
    var ev = tr.evaluations;
    if (ev.env_steps.length > 0) {
      success.push(line('evaluation: success', points(ev.env_steps,
          ev.success_rate.map(function (v) { return 100 * v; })), COLORS[2],
          {pointRadius: 3, borderWidth: 2}));
      if (data.scenario.has_obstacle) {
        success.push(line('evaluation: capture + avoid', points(ev.env_steps,
            ev.capture_avoid_rate.map(function (v) { return 100 * v; })), COLORS[3],
            {pointRadius: 3, borderWidth: 2}));
      }
    }
    if (success.length) {
      chart(g, 'Success rate over training', 'line', success, 'env steps', 'success (%)',
            {min: 0, max: 100});
    }
    if (ev.env_steps.length > 0) {
      chart(g, 'Evaluation pose errors over training', 'line', [
        line('min d (mean, m)', points(ev.env_steps, ev.min_d_mean), COLORS[0], {pointRadius: 3}),
        band('d0', ev.env_steps[0], ev.env_steps[ev.env_steps.length - 1], data.scenario.d0,
             'rgba(44,160,44,1)')
      ], 'env steps', 'min d (m)', {min: 0});
    }
  }

  // ---- Success by region -----------------------------------------------------
  function regionSection() {
    var rg = data.regions;
    var s = section('Success by region of the target range',
        'Where each evaluation episode\'s target started (x-z plane of the inertial frame; ' +
        'y in the tooltip data) and whether the policy captured it.');
    if (rg.fixed_target) {
      note(s, 'This scenario has a fixed target: every episode starts from the same target, ' +
           'so there is no region to compare.');
    }
    var ok = [], bad = [];
    rg.points.forEach(function (p) { (p.success ? ok : bad).push({x: p.x, y: p.z}); });
    var g = grid(s);
    chart(g, 'Target start positions (x, z)', 'scatter', [
      {label: 'success (' + ok.length + ')', data: ok, backgroundColor: '#2ca02c', pointRadius: 4},
      {label: 'failure (' + bad.length + ')', data: bad, backgroundColor: '#d62728',
       pointRadius: 4, pointStyle: 'crossRot', borderColor: '#d62728'}
    ], 'target x (m)', 'target z (m)');
    if (rg.cells.length) {
      var box = el('div');
      box.appendChild(el('div', {'class': 'chart-title'}, 'Success per cell of the x-z range'));
      var t = el('table');
      var head = el('tr');
      ['x range (m)', 'z range (m)', 'episodes', 'success'].forEach(function (h) {
        head.appendChild(el('th', null, h));
      });
      t.appendChild(head);
      rg.cells.forEach(function (c) {
        var tr = el('tr');
        tr.appendChild(el('td', null, fmt(c.x_lo, 2) + ' – ' + fmt(c.x_hi, 2)));
        tr.appendChild(el('td', null, fmt(c.z_lo, 2) + ' – ' + fmt(c.z_hi, 2)));
        tr.appendChild(el('td', null, String(c.episodes)));
        var rate = c.episodes ? 100 * c.successes / c.episodes : null;
        tr.appendChild(el('td', {'class': rate === null ? '' : (rate >= 50 ? 'ok' : 'bad')},
            c.episodes ? fmt(rate, 0) + ' % (' + c.successes + ')' : '—'));
        t.appendChild(tr);
      });
      box.appendChild(t);
      g.appendChild(box);
    }
  }

  summarySection();
  var replayState = replaySection();
  traceSection();
  trainingSection();
  regionSection();
  root.appendChild(el('p', {'class': 'note'}, 'Figures as JSON: the .json file beside this ' +
      'report. Generated by freefloat (docs/reports.md).'));

  var status = document.getElementById('report-status');
  if (window.__reportErrors.length === 0) {
    status.textContent = 'ok: ' + chartCount + ' charts, 3-D replay ' + replayState;
    status.setAttribute('data-status', 'ok');
    status.setAttribute('data-charts', String(chartCount));
    status.setAttribute('data-replay', replayState === 'ok' ? 'ok' : 'unavailable');
  }
  console.log('freefloat-report: ' + status.textContent);
})();
