// The hdrac 3D view: arms placed at the joint frames the Python side computed with the robot model, their
// tool frames, targets, trails of the controlled point, the PUMA's workspace boundary, a timeline and a
// readout. Static (the data of one or more logs inlined in the page) or live (frames pushed by the server).
// window.hdracView is a small read-only hook for tests and scripts.
(function () {
  'use strict';
  const THREE = MeshCat.THREE;
  const DATA = JSON.parse(document.getElementById('hdrac-data').textContent);
  // the first log's arm, then the ghosts'
  const COLORS = [{link: 0xc9ced6, joint: 0x2f6db5, trail: 0x2f6db5, target: 0xe8590c, css: '#2f6db5'},
                  {link: 0xf0b37e, joint: 0xd9480f, trail: 0xd9480f, target: 0x862e9c, css: '#d9480f'},
                  {link: 0xa9e34b, joint: 0x2b8a3e, trail: 0x2b8a3e, target: 0xc2255c, css: '#2b8a3e'},
                  {link: 0xd0bfff, joint: 0x6741d9, trail: 0x6741d9, target: 0xe67700, css: '#6741d9'}];
  const GHOST_OPACITY = 0.4;
  const TRAIL_LIVE_CAPACITY = 6000;

  function f64(b64) {
    const bin = atob(b64);
    const bytes = new Uint8Array(bin.length);
    for (let i = 0; i < bin.length; ++i) bytes[i] = bin.charCodeAt(i);
    return new Float64Array(bytes.buffer);
  }

  const num = (v) => typeof v === 'number' && isFinite(v);

  function fmt(v, digits, unit) {
    if (!num(v)) return 'n/a';
    return v.toFixed(digits) + (unit ? ' ' + unit : '');
  }

  function sci(v) {
    if (!num(v)) return 'n/a';
    return (Math.abs(v) >= 1e-3 && Math.abs(v) < 1e4) || v === 0 ? v.toPrecision(4) : v.toExponential(3);
  }

  // --- geometry helpers -------------------------------------------------------------------------------
  const Y = new THREE.Vector3(0, 1, 0);

  // A cylinder from a to b (THREE.Vector3), radius r.
  function rod(a, b, r, material) {
    const d = new THREE.Vector3().subVectors(b, a);
    const len = d.length();
    if (len < 1e-9) return null;
    const mesh = new THREE.Mesh(new THREE.CylinderGeometry(r, r, len, 20), material);
    mesh.position.copy(a).addScaledVector(d, 0.5);
    mesh.quaternion.setFromUnitVectors(Y, d.clone().normalize());
    return mesh;
  }

  // x red, y green, z blue; over: drawn over everything (a frame inside the tool's)
  function triad(len, opacity, over) {
    const g = new THREE.Group();
    const axes = [[new THREE.Vector3(len, 0, 0), 0xd62828], [new THREE.Vector3(0, len, 0), 0x2b9348],
                  [new THREE.Vector3(0, 0, len), 0x1d4ed8]];
    for (const [end, color] of axes) {
      const m = new THREE.MeshBasicMaterial({color: color, transparent: opacity < 1, opacity: opacity,
                                             depthTest: !over});
      const r = rod(new THREE.Vector3(), end, len * (over ? 0.07 : 0.04), m);
      if (over) r.renderOrder = 12;
      g.add(r);
    }
    return g;
  }

  // --- one arm: links placed at logged frames -------------------------------------------------------
  class Arm {
    constructor(scene, robot, index, ghost) {
      this.robot = robot;
      this.n = robot.num_joints;
      this.root = new THREE.Group();
      scene.add(this.root);
      const c = COLORS[index % COLORS.length];
      const op = ghost ? GHOST_OPACITY : 1;
      const mat = (color, extra) => new THREE.MeshStandardMaterial(Object.assign(
        {color: color, roughness: 0.6, metalness: 0.1, transparent: ghost, opacity: op, depthWrite: !ghost},
        extra || {}));
      const linkMat = mat(c.link), jointMat = mat(c.joint), toolMat = mat(0x495057);
      const r = robot.link_radius;
      // origins[i]: frame i+1 in frame i at q = 0 (frame 0 is the base), [x y z qw qx qy qz]; the last is the tool.
      const origin = (i) => new THREE.Vector3(robot.origins[i][0], robot.origins[i][1], robot.origins[i][2]);
      // The base: a pedestal from the floor to frame 1's origin.
      const base = new THREE.Group();
      const o1 = origin(0);
      const ped = rod(new THREE.Vector3(o1.x, o1.y, robot.floor_z), o1, r * 1.25, linkMat);
      if (ped) base.add(ped);
      const foot = new THREE.Mesh(new THREE.BoxGeometry(r * 6, r * 6, r * 0.6), linkMat);
      foot.position.set(o1.x, o1.y, robot.floor_z + r * 0.3);
      base.add(foot);
      this.root.add(base);
      this.links = [];
      for (let i = 0; i < this.n + 1; ++i) {
        const g = new THREE.Group();
        if (i < this.n) {
          const joint = new THREE.Mesh(new THREE.CylinderGeometry(r * 1.35, r * 1.35, r * 3.2, 24), jointMat);
          joint.rotation.x = Math.PI / 2;   // the joint axis is the frame's z
          g.add(joint);
          // The link to the next frame: along this joint's axis first, then straight to the next origin.
          const next = origin(i + 1);
          const corner = new THREE.Vector3(0, 0, next.z);
          for (const part of [rod(new THREE.Vector3(), corner, r, linkMat), rod(corner, next, r, linkMat)])
            if (part) g.add(part);
        } else {
          g.add(triad(robot.reach * 0.12, op));
          const flange = new THREE.Mesh(new THREE.BoxGeometry(r * 2.4, r * 2.4, r * 0.8), toolMat);
          g.add(flange);
        }
        g.matrixAutoUpdate = true;
        this.root.add(g);
        this.links.push(g);
      }
      // The controlled point's target and trail.
      const tmat = new THREE.MeshStandardMaterial({color: c.target, transparent: ghost, opacity: ghost ? 0.6 : 1});
      this.target = new THREE.Mesh(new THREE.SphereGeometry(r * 1.1, 24, 16), tmat);
      this.target.visible = false;
      this.root.add(this.target);
      this.targetTriad = triad(robot.reach * 0.1, ghost ? 0.6 : 1);
      this.targetTriad.visible = false;
      this.root.add(this.targetTriad);
      // A trajectory's desired path x_d (dashed, whole) and its moving set-point.
      this.desiredGeom = new THREE.BufferGeometry();
      this.desiredPath = new THREE.Line(this.desiredGeom, new THREE.LineDashedMaterial(
        {color: 0x212529, dashSize: robot.reach * 0.02, gapSize: robot.reach * 0.015, depthTest: false,
         transparent: ghost, opacity: ghost ? 0.5 : 1}));
      this.desiredPath.frustumCulled = false;
      this.desiredPath.renderOrder = 9;
      this.desiredPath.visible = false;
      this.root.add(this.desiredPath);
      this.setpoint = new THREE.Mesh(new THREE.OctahedronGeometry(r * 0.7),
                                     new THREE.MeshBasicMaterial({color: 0x212529, depthTest: false}));
      this.setpoint.renderOrder = 11;
      this.setpoint.visible = false;
      this.root.add(this.setpoint);
      // its frame R_d (HDRAC_STATUS.desired_orientation), shorter and thicker than the tool's, over it
      this.setpointTriad = triad(robot.reach * 0.08, ghost ? 0.45 : 0.75, true);
      this.setpointTriad.visible = false;
      this.showSetpointFrame = true;
      this.root.add(this.setpointTriad);
      this.trailGeom = new THREE.BufferGeometry();
      // drawn over everything: the controlled point is inside the wrist
      this.trail = new THREE.Line(this.trailGeom, new THREE.LineBasicMaterial({color: c.trail, depthTest: false}));
      this.trail.frustumCulled = false;
      this.trail.renderOrder = 10;
      this.root.add(this.trail);
      this.trailDots = new THREE.Points(this.trailGeom, new THREE.PointsMaterial(
        {color: c.trail, size: 3, sizeAttenuation: false, depthTest: false}));
      this.trailDots.frustumCulled = false;
      this.trailDots.renderOrder = 10;
      this.root.add(this.trailDots);
      this.point = new THREE.Mesh(new THREE.SphereGeometry(r * 0.45, 16, 12),
                                  new THREE.MeshBasicMaterial({color: c.trail, depthTest: false}));
      this.point.renderOrder = 11;
      this.root.add(this.point);
      // The PUMA's workspace boundary: the N = 0 cylinder about joint 1's axis.
      this.boundary = null;
      if (robot.boundary) {
        const b = robot.boundary;
        const h = b.z_max - b.z_min;
        const cyl = new THREE.Mesh(new THREE.CylinderGeometry(b.radius, b.radius, h, 64, 1, true),
          new THREE.MeshBasicMaterial({color: 0x7048e8, transparent: true, opacity: ghost ? 0.06 : 0.12,
                                       side: THREE.DoubleSide, depthWrite: false}));
        const rings = new THREE.Group();
        const ringMat = new THREE.LineBasicMaterial({color: 0x7048e8, transparent: true, opacity: 0.7});
        for (let k = 0; k <= 4; ++k) {
          const pts = [];
          for (let s = 0; s <= 96; ++s) {
            const a = 2 * Math.PI * s / 96;
            pts.push(new THREE.Vector3(b.radius * Math.cos(a), -h / 2 + h * k / 4, b.radius * Math.sin(a)));
          }
          rings.add(new THREE.Line(new THREE.BufferGeometry().setFromPoints(pts), ringMat));
        }
        this.boundary = new THREE.Group();
        this.boundary.add(cyl, rings);
        const axis = new THREE.Vector3(b.axis[0], b.axis[1], b.axis[2]).normalize();
        this.boundary.quaternion.setFromUnitVectors(Y, axis);
        const centre = new THREE.Vector3(b.point[0], b.point[1], b.point[2]);
        // centre the cylinder at the middle of its z range along the axis
        const t = ((b.z_min + b.z_max) / 2 - centre.z) / (Math.abs(axis.z) > 1e-9 ? axis.z : 1);
        this.boundary.position.copy(centre).addScaledVector(axis, t);
        this.root.add(this.boundary);
      }
    }

    // poses: array-like of (n + 1) * 7 numbers from index off: [x y z qw qx qy qz] per frame.
    setPoses(poses, off) {
      for (let i = 0; i < this.n + 1; ++i) {
        const o = off + 7 * i;
        const g = this.links[i];
        g.position.set(poses[o], poses[o + 1], poses[o + 2]);
        g.quaternion.set(poses[o + 4], poses[o + 5], poses[o + 6], poses[o + 3]);
      }
    }

    setPoint(p) {
      this.point.position.set(p[0], p[1], p[2]);
    }

    // xyz: Float32Array of the path's points; count of them drawn
    setDesiredPath(xyz, count) {
      if (this.desiredGeom.attributes.position?.array !== xyz)
        this.desiredGeom.setAttribute('position', new THREE.BufferAttribute(xyz, 3));
      this.desiredGeom.attributes.position.needsUpdate = true;
      this.desiredGeom.setDrawRange(0, count);
      this.desiredPath.computeLineDistances();
      this.desiredPath.visible = count > 1;
    }

    // p: x_d; quat: R_d [w x y z], or null without one
    setSetpoint(p, quat) {
      const ok = p && num(p[0]) && num(p[1]) && num(p[2]);
      this.setpoint.visible = !!ok;
      if (ok) this.setpoint.position.set(p[0], p[1], p[2]);
      this.setpointQ = ok && quat && num(quat[0]) && num(quat[1]) && num(quat[2]) && num(quat[3]);
      this.setpointTriad.visible = this.setpointQ && this.showSetpointFrame;
      if (this.setpointQ) {
        this.setpointTriad.position.copy(this.setpoint.position);
        this.setpointTriad.quaternion.set(quat[1], quat[2], quat[3], quat[0]);
      }
    }

    setSetpointFrameShown(on) {
      this.showSetpointFrame = on;
      this.setpointTriad.visible = !!this.setpointQ && on;
    }

    setTarget(p, quat) {
      const ok = p && num(p[0]) && num(p[1]) && num(p[2]);
      this.target.visible = !!ok;
      if (ok) this.target.position.set(p[0], p[1], p[2]);
      const showQ = ok && quat && num(quat[0]);
      this.targetTriad.visible = !!showQ;
      if (showQ) {
        this.targetTriad.position.copy(this.target.position);
        this.targetTriad.quaternion.set(quat[1], quat[2], quat[3], quat[0]);
      }
    }

    // Joint angles read back from the scene: frame i = frame i-1 * origin_i * Rz(q_i).
    jointAngles() {
      const out = [];
      let prev = new THREE.Quaternion();
      for (let i = 0; i < this.n; ++i) {
        const o = this.robot.origins[i];
        const qo = new THREE.Quaternion(o[4], o[5], o[6], o[3]);
        const cur = this.links[i].quaternion;
        const rel = qo.clone().invert().multiply(prev.clone().invert()).multiply(cur);  // = Rz(q_i)
        const m = new THREE.Matrix4().makeRotationFromQuaternion(rel).elements;     // column-major
        out.push(Math.atan2(m[1], m[0]));
        prev = cur.clone();
      }
      return out;
    }

    worldPoints() {
      this.root.updateMatrixWorld(true);
      return this.links.map((g) => new THREE.Vector3().setFromMatrixPosition(g.matrixWorld));
    }
  }

  // --- the scene ---------------------------------------------------------------------------------------
  const container = document.getElementById('view');
  let renderer;
  try {
    renderer = new THREE.WebGLRenderer({antialias: true});
  } catch (e) {
    document.getElementById('fatal').textContent = 'This page needs WebGL: ' + e.message;
    document.getElementById('fatal').style.display = 'block';
    throw e;
  }
  renderer.setPixelRatio(window.devicePixelRatio || 1);
  container.appendChild(renderer.domElement);
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(0xeef0f3);
  scene.add(new THREE.HemisphereLight(0xffffff, 0x8d939b, 0.75));
  const sun = new THREE.DirectionalLight(0xffffff, 0.65);
  sun.position.set(2, -3, 5);
  scene.add(sun);
  const camera = new THREE.PerspectiveCamera(40, 1, 0.01, 100);
  camera.up.set(0, 0, 1);
  // The camera looks from +x (a little to the side, a little from above): the ghost, at +y, is on the right.
  const view = {target: new THREE.Vector3(), dist: 3, az: 0.45, el: 0.28, home: null};
  let dirty = true;

  function placeCamera() {
    const ce = Math.cos(view.el);
    camera.position.set(view.target.x + view.dist * ce * Math.cos(view.az),
                        view.target.y + view.dist * ce * Math.sin(view.az),
                        view.target.z + view.dist * Math.sin(view.el));
    camera.lookAt(view.target);
    dirty = true;
  }

  function resize() {
    const w = container.clientWidth, h = container.clientHeight;
    renderer.setSize(w, h);
    camera.aspect = w / Math.max(h, 1);
    camera.updateProjectionMatrix();
    dirty = true;
  }
  window.addEventListener('resize', resize);

  // Orbit: left drag turns, right (or shift) drag pans, the wheel zooms, a double click goes home.
  (function controls() {
    const el = renderer.domElement;
    let drag = null;
    el.addEventListener('contextmenu', (e) => e.preventDefault());
    el.addEventListener('pointerdown', (e) => {
      drag = {x: e.clientX, y: e.clientY, pan: e.button === 2 || e.shiftKey};
      el.setPointerCapture(e.pointerId);
    });
    el.addEventListener('pointerup', () => { drag = null; });
    el.addEventListener('pointermove', (e) => {
      if (!drag) return;
      const dx = e.clientX - drag.x, dy = e.clientY - drag.y;
      drag.x = e.clientX;
      drag.y = e.clientY;
      if (drag.pan) {
        const s = view.dist * 0.0015;
        const right = new THREE.Vector3().setFromMatrixColumn(camera.matrixWorld, 0);
        const up = new THREE.Vector3().setFromMatrixColumn(camera.matrixWorld, 1);
        view.target.addScaledVector(right, -dx * s).addScaledVector(up, dy * s);
      } else {
        view.az -= dx * 0.008;
        view.el = Math.max(-1.5, Math.min(1.5, view.el + dy * 0.008));
      }
      placeCamera();
    });
    el.addEventListener('wheel', (e) => {
      e.preventDefault();
      view.dist *= Math.exp(e.deltaY * 0.001);
      placeCamera();
    }, {passive: false});
    el.addEventListener('dblclick', () => { Object.assign(view, view.home, {target: view.home.target.clone()}); placeCamera(); });
  })();

  function frameCamera(points) {
    const sphere = new THREE.Box3().setFromPoints(points).getBoundingSphere(new THREE.Sphere());
    view.target.copy(sphere.center);
    const halfFov = THREE.MathUtils.degToRad(camera.fov) / 2;
    const fit = Math.min(halfFov, Math.atan(Math.tan(halfFov) * camera.aspect));   // the narrower of the two
    view.dist = Math.max(sphere.radius, 0.25) / Math.sin(fit) * 0.9;
    view.home = {target: view.target.clone(), dist: view.dist, az: view.az, el: view.el};
    placeCamera();
  }

  function addFloor(z, extent, centre) {
    const grid = new THREE.GridHelper(extent, Math.round(extent / 0.1), 0xa5abb3, 0xd3d7dc);
    grid.rotation.x = Math.PI / 2;
    grid.position.set(centre.x, centre.y, z);
    scene.add(grid);
  }

  // --- UI ---------------------------------------------------------------------------------------------------
  const ui = {
    play: document.getElementById('play'), scrub: document.getElementById('scrub'),
    time: document.getElementById('time'), speed: document.getElementById('speed'),
    overlay: document.getElementById('overlay'), readout: document.getElementById('readout'),
    setframe: document.getElementById('setframe'),
    live: document.getElementById('live'),
  };
  const SCRUB_STEPS = 10000;

  function readoutHtml(label, color, robot, s) {
    let h = '<div class="log"><div class="title"><span class="swatch" style="background:' + color + '"></span>' +
      label + '</div><table>';
    const row = (k, v) => { h += '<tr><td>' + k + '</td><td>' + v + '</td></tr>'; };
    if (s && s.age_ms !== undefined) row('state seq', s.k);
    else row('frame', s ? s.k + ' / ' + (s.count - 1) : 'n/a');
    row('t', s ? fmt(s.t, 3, 's') : 'n/a');
    if (s && s.age_ms !== undefined) row('state age', fmt(s.age_ms, 1, 'ms'));
    row('position error', s ? fmt(s.err * 1e3, 3, 'mm') : 'n/a');
    if (s && robot.task === 'pose') row('orientation error', fmt(s.oerr, 5, 'rad'));
    row('σ<sub>min</sub>', s ? sci(s.sigma) : 'n/a');
    row('ρ', s ? sci(s.rho) : 'n/a');
    row('ρ<sub>r</sub>', s ? fmt(s.rho_r, 3, '1/s') : 'n/a');
    if (robot.boundary) row('N', s ? fmt(s.N * 1e3, 2, 'mm') : 'n/a');
    if (s && s.faults) row('faults', '<b class="bad">0x' + s.faults.toString(16) + '</b>');
    h += '</table><div class="tau">';
    for (let j = 0; j < robot.num_joints; ++j) {
      const tau = s && s.tau ? s.tau[j] : NaN, lim = robot.effort[j];
      const frac = num(tau) && lim > 0 ? Math.abs(tau) / lim : NaN;
      const w = num(frac) ? Math.min(frac, 1) * 100 : 0;
      const cls = !num(frac) ? '' : frac > 1 ? 'over' : frac > 0.8 ? 'near' : 'ok';
      h += '<div class="bar" title="joint ' + (j + 1) + '"><span class="jn">τ' + (j + 1) + '</span>' +
        '<span class="track"><span class="fill ' + cls + '" style="width:' + w.toFixed(1) + '%"></span></span>' +
        '<span class="val">' + (num(tau) ? tau.toFixed(1) : 'n/a') + ' / ' + lim.toFixed(1) + ' N·m' +
        (frac > 1 ? ' <b class="bad">' + frac.toFixed(1) + '×</b>' : '') + '</span></div>';
    }
    return h + '</div></div>';
  }

  // --- static mode: the logs in the page -------------------------------------------------------------
  function Recording(d) {
    this.d = d;
    this.n = d.robot.num_joints;
    this.t = f64(d.t);
    this.poses = f64(d.poses);
    this.point = f64(d.point);
    this.target = d.target ? f64(d.target) : null;
    this.targetQ = d.target_orientation ? f64(d.target_orientation) : null;
    this.desired = d.desired ? f64(d.desired) : null;
    this.desiredQ = d.desired_orientation ? f64(d.desired_orientation) : null;
    this.count = this.t.length;
    this.r = {};
    for (const key of Object.keys(d.readout)) this.r[key] = f64(d.readout[key]);
    this.tau = d.torque ? f64(d.torque) : null;
    const trail = new Float32Array(this.count * 3);
    for (let i = 0; i < trail.length; ++i) trail[i] = this.point[i];
    this.trail = trail;
  }
  Recording.prototype.frameAt = function (t) {   // the last frame with time <= t
    let lo = 0, hi = this.count - 1;
    if (t <= this.t[0]) return 0;
    while (lo < hi) {
      const mid = (lo + hi + 1) >> 1;
      if (this.t[mid] <= t) lo = mid; else hi = mid - 1;
    }
    return lo;
  };
  Recording.prototype.sample = function (k) {
    const g = (key) => (this.r[key] ? this.r[key][k] : NaN);
    return {k: k, count: this.count, t: this.t[k], err: g('position_error'), oerr: g('orientation_error'),
            sigma: g('sigma_min'), rho: g('rho'), rho_r: g('rho_r'), N: g('sing_N'), faults: g('faults') || 0,
            tau: this.tau ? Array.from(this.tau.subarray(k * this.n, (k + 1) * this.n)) : null};
  };

  const state = {t: 0, playing: false, speed: 1, lastWall: null, frames: [], tEnd: 0, ghostSpacing: 0,
                 ghostAz: view.az};
  const recs = [], arms = [];

  function showStatic(t, k0) {
    state.t = t;
    recs.forEach((rec, i) => {
      const k = i === 0 && k0 !== undefined ? k0 : rec.frameAt(t);
      state.frames[i] = k;
      arms[i].setPoses(rec.poses, k * (rec.n + 1) * 7);
      const tq = rec.targetQ ? Array.from(rec.targetQ.subarray(4 * k, 4 * k + 4)) : null;
      arms[i].setTarget(rec.target ? Array.from(rec.target.subarray(3 * k, 3 * k + 3)) : null, tq);
      arms[i].trailGeom.setDrawRange(0, k + 1);
      arms[i].setPoint(rec.point.subarray(3 * k, 3 * k + 3));
      if (rec.desired)
        arms[i].setSetpoint(rec.desired.subarray(3 * k, 3 * k + 3), rec.desiredQ ? rec.desiredQ.subarray(4 * k, 4 * k + 4) : null);
    });
    dirty = true;
  }

  function updateStaticReadout() {   // once per drawn frame, not per seek
    const t = state.t;
    ui.time.textContent = 't = ' + t.toFixed(3) + ' s / ' + state.tEnd.toFixed(3) + ' s';
    ui.scrub.value = state.tEnd > 0 ? Math.round(t / state.tEnd * SCRUB_STEPS) : 0;
    ui.readout.innerHTML = recs.map((rec, i) => readoutHtml(rec.d.label, COLORS[i % COLORS.length].css,
      rec.d.robot, rec.sample(state.frames[i]))).join('');
  }

  function setPlaying(p) {
    state.playing = p;
    state.lastWall = null;
    ui.play.textContent = p ? '❚❚' : '▶';
    ui.play.title = p ? 'pause' : 'play';
  }

  // Beside: the ghost's base one workspace width to the right, square to the home view.
  function ghostOffset(i) {
    const s = ui.overlay.checked ? 0 : i * state.ghostSpacing;
    return new THREE.Vector3(-Math.sin(state.ghostAz) * s, Math.cos(state.ghostAz) * s, 0);
  }

  function applyGhostOffset() {
    arms.forEach((arm, i) => arm.root.position.copy(ghostOffset(i)));
    dirty = true;
  }

  function hashTime() {
    const m = /(?:^#|[#&])t=([0-9.eE+-]+)/.exec(location.hash);
    if (!m) return null;
    const s = parseFloat(m[1]);
    return isFinite(s) ? Math.max(0, Math.min(s, state.tEnd)) : null;
  }

  function startStatic() {
    DATA.logs.forEach((d, i) => {
      const rec = new Recording(d);
      recs.push(rec);
      const arm = new Arm(scene, d.robot, i, i > 0);
      arm.trailGeom.setAttribute('position', new THREE.BufferAttribute(rec.trail, 3));
      if (rec.desired) arm.setDesiredPath(Float32Array.from(rec.desired), rec.count);
      arms.push(arm);
      state.tEnd = Math.max(state.tEnd, rec.t[rec.count - 1]);
    });
    const reach = Math.max.apply(null, recs.map((r) => r.d.robot.reach));
    state.ghostSpacing = 1.1 * reach;
    ui.overlay.parentElement.style.display = recs.length > 1 ? '' : 'none';
    applyGhostOffset();
    const pts = [];
    recs.forEach((rec, i) => {
      const off = ghostOffset(i);
      for (let k = 0; k < rec.count; k += Math.max(1, Math.floor(rec.count / 200)))
        for (let f = 0; f <= rec.n; ++f) {
          const o = (k * (rec.n + 1) + f) * 7;
          pts.push(new THREE.Vector3(rec.poses[o], rec.poses[o + 1], rec.poses[o + 2]).add(off));
        }
      pts.push(new THREE.Vector3(0, 0, rec.d.robot.floor_z).add(off));
    });
    const box = new THREE.Box3().setFromPoints(pts);
    const centre = box.getCenter(new THREE.Vector3());
    const size = box.getSize(new THREE.Vector3());
    addFloor(Math.min.apply(null, recs.map((r) => r.d.robot.floor_z)), Math.ceil((Math.max(size.x, size.y) + 0.6) * 5) / 5,
             centre);
    frameCamera(pts);
    ui.play.addEventListener('click', () => {
      if (!state.playing && state.t >= state.tEnd) showStatic(0);
      setPlaying(!state.playing);
    });
    ui.scrub.addEventListener('input', () => {
      setPlaying(false);
      showStatic(ui.scrub.value / SCRUB_STEPS * state.tEnd);
    });
    ui.speed.addEventListener('change', () => { state.speed = parseFloat(ui.speed.value); });
    ui.overlay.addEventListener('change', applyGhostOffset);
    window.addEventListener('hashchange', () => {
      const s = hashTime();
      if (s !== null) { setPlaying(false); showStatic(s); }
    });
    const s = hashTime();
    showStatic(s === null ? 0 : s);
    setPlaying(s === null);
  }

  // --- live mode: frames pushed by the server, a few in flight at most ------------------------------
  const live = {robot: null, arm: null, frames: 0, last: null, trail: null, trailLen: 0, error: null};

  function startLive() {
    ui.scrub.style.display = 'none';
    ui.speed.parentElement.style.display = 'none';
    ui.overlay.parentElement.style.display = 'none';
    ui.live.style.display = '';
    ui.live.textContent = 'live: waiting for the robot';
    ui.play.title = 'freeze the view';
    setPlaying(true);
    ui.play.addEventListener('click', () => setPlaying(!state.playing));
    // The server pushes the newest frame, and only while fewer than a few of this page's frames are
    // unacknowledged: each is acknowledged once it is in the scene, so a slow page is sent fewer frames,
    // never a queue of old ones.
    const source = new EventSource(DATA.live.events);
    let client = null;
    source.addEventListener('hello', (e) => { client = JSON.parse(e.data).client; });
    source.addEventListener('robot', (e) => liveRobot(JSON.parse(e.data)));
    source.addEventListener('frame', (e) => {
      liveFrame(JSON.parse(e.data));
      fetch(DATA.live.ack + '?client=' + client, {method: 'POST', cache: 'no-store'}).catch(() => {});
    });
    source.addEventListener('problem', (e) => {
      live.error = JSON.parse(e.data).error;
      ui.live.textContent = 'live: ' + live.error;
    });
    source.addEventListener('error', () => {
      ui.live.textContent = 'live: no connection to the server (trying again)';
    });
    setInterval(updateLiveReadout, 100);
  }

  function liveRobot(d) {
    if (live.arm) scene.remove(live.arm.root);   // a new run: rebuild the arm for its robot
    live.robot = d;
    live.arm = new Arm(scene, d.robot, 0, false);
    live.trail = new Float32Array(TRAIL_LIVE_CAPACITY * 3);
    live.trailLen = 0;
    live.arm.trailGeom.setAttribute('position', new THREE.BufferAttribute(live.trail, 3));
    live.arm.trailGeom.setDrawRange(0, 0);
    live.desired = new Float32Array(TRAIL_LIVE_CAPACITY * 3);
    live.desiredLen = 0;
    const pts = [new THREE.Vector3(0, 0, d.robot.floor_z)];
    for (let i = 0; i < d.robot.rest.length; i += 7)
      pts.push(new THREE.Vector3(d.robot.rest[i], d.robot.rest[i + 1], d.robot.rest[i + 2]));
    const r = 0.6 * d.robot.reach;
    pts.push(new THREE.Vector3(r, r, r), new THREE.Vector3(-r, -r, r));
    if (!live.floor) { addFloor(d.robot.floor_z, Math.ceil(2.4 * r + 1), new THREE.Vector3()); live.floor = true; }
    frameCamera(pts);
    live.arm.setPoses(d.robot.rest, 0);
    ui.live.textContent = 'live: ' + d.label + ' — waiting for states';
    dirty = true;
  }

  function liveFrame(f) {
    if (!live.arm) return;
    live.frames += 1;
    if (!state.playing) return;
    live.last = f;
    live.arm.setPoses(f.poses, 0);
    live.arm.setTarget(f.target, f.target_orientation);
    live.arm.setSetpoint(f.desired, f.desired_orientation);
    if (f.desired) {   // a trajectory: the path x_d followed so far
      if (live.desiredLen === TRAIL_LIVE_CAPACITY) {
        live.desired.copyWithin(0, TRAIL_LIVE_CAPACITY * 3 / 2);
        live.desiredLen = TRAIL_LIVE_CAPACITY / 2;
      }
      live.desired.set(f.desired, live.desiredLen * 3);
      live.desiredLen += 1;
      live.arm.setDesiredPath(live.desired, live.desiredLen);
    }
    if (live.trailLen === TRAIL_LIVE_CAPACITY) {   // keep the newer half
      live.trail.copyWithin(0, TRAIL_LIVE_CAPACITY * 3 / 2);
      live.trailLen = TRAIL_LIVE_CAPACITY / 2;
    }
    live.trail.set(f.point, live.trailLen * 3);
    live.arm.setPoint(f.point);
    live.trailLen += 1;
    live.arm.trailGeom.attributes.position.needsUpdate = true;
    live.arm.trailGeom.setDrawRange(0, live.trailLen);
    dirty = true;
  }

  function liveAgeMs() {
    // real-time runs stamp states with wall time (µs since 1970); lockstep runs with simulation time
    if (!live.last || live.last.utime < 1e12) return undefined;
    return Date.now() - live.last.utime / 1000;
  }

  function updateLiveReadout() {
    if (!live.robot) return;
    const f = live.last;
    const s = f ? Object.assign({k: f.seq, count: NaN, t: f.t, age_ms: liveAgeMs()}, f.readout) : null;
    if (s) s.count = f.seq + 1;
    ui.readout.innerHTML = readoutHtml(live.robot.label, COLORS[0].css, live.robot.robot, s);
    if (f) {
      ui.time.textContent = (f.utime >= 1e12 ? 'real time' : 'lockstep') + ', t = ' + f.t.toFixed(3) + ' s';
      ui.live.textContent = 'live: ' + live.robot.label + ' — ' + live.frames + ' frames shown' +
        (f.dropped ? ', ' + f.dropped + ' states skipped (latest wins)' : '');
    }
  }

  // --- render loop ------------------------------------------------------------------------------------------
  let lastLoop = null, frameMs = null;   // the drawing interval, smoothed
  function loop(now) {
    if (lastLoop !== null) frameMs = frameMs === null ? now - lastLoop : 0.9 * frameMs + 0.1 * (now - lastLoop);
    lastLoop = now;
    if (!DATA.live && state.playing) {
      if (state.lastWall !== null) {
        let t = state.t + (now - state.lastWall) / 1000 * state.speed;
        if (t >= state.tEnd) { t = state.tEnd; setPlaying(false); }
        showStatic(t);
      } else {
        state.playOrigin = now - state.t * 1000 / state.speed;   // when t = 0 was, at this speed
      }
      state.lastWall = now;
    }
    if (dirty) {
      if (!DATA.live) updateStaticReadout();
      renderer.render(scene, camera);
      dirty = false;
    }
    requestAnimationFrame(loop);
  }

  ui.setframe.addEventListener('change', () => {
    (DATA.live ? (live.arm ? [live.arm] : []) : arms).forEach((a) => a.setSetpointFrameShown(ui.setframe.checked));
    dirty = true;
  });

  resize();
  if (DATA.live) startLive(); else startStatic();
  requestAnimationFrame(loop);

  // --- the hook -------------------------------------------------------------------------------------------------
  function armAt(i) {
    const a = DATA.live ? (i ? null : live.arm) : arms[i || 0];
    if (!a) throw new Error('no arm ' + (i || 0));
    return a;
  }
  window.hdracView = {
    ready: true,
    mode: DATA.live ? 'live' : 'static',
    logs: () => (DATA.live ? (live.robot ? [live.robot] : []) : DATA.logs).map((d) => ({
      label: d.label, num_joints: d.robot.num_joints, robot: d.robot.name, boundary: !!d.robot.boundary,
      frames: DATA.live ? live.frames : f64(d.t).length, states: d.states})),
    time: () => state.t,
    duration: () => state.tEnd,
    playing: () => state.playing,
    // milliseconds since playback, as last started, was at t = 0 (null before it first played)
    sincePlayOrigin: () => (state.playOrigin === undefined ? null : performance.now() - state.playOrigin),
    frame: (i) => state.frames[i || 0],
    seek: (k) => {
      if (DATA.live) throw new Error('seek: not in live mode');
      const rec = recs[0];
      if (!(k >= 0 && k < rec.count)) throw new Error('seek: frame ' + k + ' not in 0..' + (rec.count - 1));
      setPlaying(false);
      showStatic(rec.t[k], k);
      return state.frames.slice();
    },
    seekTime: (s) => {
      if (DATA.live) throw new Error('seekTime: not in live mode');
      setPlaying(false);
      showStatic(Math.max(0, Math.min(Number(s), state.tEnd)));
      return state.frames.slice();
    },
    jointAngles: (i) => armAt(i).jointAngles(),
    // arm i's desired path (points drawn, visible), set-point and its frame R_d [w x y z] (null when not
    // shown), and the tool frame's orientation
    desired: (i) => {
      const a = armAt(i);
      const pos = a.desiredGeom.attributes.position;
      const wxyz = (q) => [q.w, q.x, q.y, q.z];
      return {points: a.desiredPath.visible ? a.desiredGeom.drawRange.count : 0,
              first: pos ? Array.from(pos.array.subarray(0, 3)) : null,
              setpoint: a.setpoint.visible ? a.setpoint.position.toArray() : null,
              orientation: a.setpointTriad.visible ? wxyz(a.setpointTriad.quaternion) : null,
              tool: wxyz(a.links[a.n].quaternion)};
    },
    // page positions (CSS pixels) of the frame origins (joints 1..n, tool) of arm i
    screenPoints: (i) => {
      const box = container.getBoundingClientRect();
      camera.updateMatrixWorld();
      return armAt(i).worldPoints().map((p) => {
        const v = p.clone().project(camera);
        return [box.left + (v.x + 1) / 2 * box.width, box.top + (1 - v.y) / 2 * box.height];
      });
    },
    frameMs: () => frameMs,
    // milliseconds from the start of navigation to this script's end
    loadMs: performance.now(),
    liveState: () => (live.last ? {utime: live.last.utime, seq: live.last.seq, age_ms: liveAgeMs(),
                                    frames: live.frames,
                                    server_ms: live.last.composed_ms - live.last.utime / 1000} : null),
  };
})();
