// postgrasp's 3D viewer: draws the scene embedded by `postgrasp sweep --html` (or
// `live --html`) with three.js (the global THREE, inlined beside this script).
// Frames: world z up, metres. Poses arrive as 12 numbers, row-major [R | t].
// The arm is posed by the same FK as the crate's Chain::forward: per dof,
// moving = moving_prev * pre * Rz(q) (or Tz(q)); link = moving * moving_from_link.
(function () {
  'use strict';
  const D = JSON.parse(document.getElementById('postgrasp-data').textContent);
  const R = D.robot;
  const $ = (id) => document.getElementById(id);

  // ---------- decoding ----------
  function f32(b64) {
    const bin = atob(b64);
    const u = new Uint8Array(bin.length);
    for (let i = 0; i < bin.length; i++) u[i] = bin.charCodeAt(i);
    return new Float32Array(u.buffer);
  }
  function mat(a) {
    const m = new THREE.Matrix4();
    m.set(a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7], a[8], a[9], a[10], a[11], 0, 0, 0, 1);
    return m;
  }
  function rows12(m) {
    const e = m.elements; // column-major
    return [e[0], e[4], e[8], e[12], e[1], e[5], e[9], e[13], e[2], e[6], e[10], e[14]];
  }

  // ---------- kinematics ----------
  const worldFromBase = mat(R.world_from_base);
  const pre = R.dofs.map((d) => mat(d.pre));
  const movingFromLink = R.links.map((l) => mat(l.moving_from_link));
  const dof = R.dofs.length;
  const tmp = new THREE.Matrix4();
  /** world_from_link for every link at joint vector q. */
  function fk(q) {
    const moving = [];
    const m = worldFromBase.clone();
    for (let i = 0; i < dof; i++) {
      m.multiply(pre[i]);
      if (R.dofs[i].kind === 'revolute') tmp.makeRotationZ(q[i]);
      else tmp.makeTranslation(0, 0, q[i]);
      m.multiply(tmp);
      moving.push(m.clone());
    }
    return R.links.map((l, i) =>
      (l.moving === null ? worldFromBase.clone() : moving[l.moving].clone()).multiply(movingFromLink[i]));
  }

  // ---------- joints ----------
  const steps = D.steps;
  const fullCache = new Map();
  const J = D.joints;
  const keyPos = new Map(J.keyframes.grasps.map((g, i) => [g, i]));
  let keyData = null;
  const liveRows = D.live ? D.live.rows.map((r) => null) : [];
  /** How grasp g's motion is embedded: 'full', 'keyframes' or null. */
  function embedding(g) {
    if (J.full[g] !== undefined) return 'full';
    if (keyPos.has(g)) return 'keyframes';
    return null;
  }
  /** Joint vector of grasp g at step k (an array of dof numbers), or null. */
  function jointsAt(g, k, liveRow) {
    if (liveRow !== undefined && liveRow !== null && D.live) {
      if (!liveRows[liveRow]) liveRows[liveRow] = f32(D.live.rows[liveRow]);
      const q = liveRows[liveRow];
      return Array.from(q.subarray(k * dof, (k + 1) * dof));
    }
    const how = embedding(g);
    if (how === 'full') {
      if (!fullCache.has(g)) fullCache.set(g, f32(J.full[g]));
      return Array.from(fullCache.get(g).subarray(k * dof, (k + 1) * dof));
    }
    if (how === 'keyframes') {
      if (!keyData) keyData = f32(J.keyframes.data);
      const ks = J.keyframes.steps;
      const base = keyPos.get(g) * ks.length * dof;
      let j = 0;
      while (j + 1 < ks.length && ks[j + 1] <= k) j++;
      const a = keyData.subarray(base + j * dof, base + (j + 1) * dof);
      if (j + 1 >= ks.length || ks[j] === k) return Array.from(a);
      const b = keyData.subarray(base + (j + 1) * dof, base + (j + 2) * dof);
      const s = (k - ks[j]) / (ks[j + 1] - ks[j]);
      return Array.from(a, (v, i) => v + s * (b[i] - v));
    }
    return null;
  }

  // ---------- three.js scene ----------
  const view = $('view');
  const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
  renderer.setPixelRatio(window.devicePixelRatio || 1);
  renderer.setClearColor(0xf4f4f2);
  view.appendChild(renderer.domElement);
  const scene = new THREE.Scene();
  const camera = new THREE.PerspectiveCamera(45, 1, 0.01, 100);
  camera.up.set(0, 0, 1);
  const controls = new THREE.OrbitControls(camera, renderer.domElement);
  controls.enableDamping = false;
  scene.add(new THREE.AmbientLight(0xffffff, 0.55));
  const sun = new THREE.DirectionalLight(0xffffff, 1.6);
  sun.position.set(2, -3, 4);
  scene.add(sun);
  const grid = new THREE.GridHelper(2, 20, 0xbbbbbb, 0xdddddd);
  grid.rotation.x = Math.PI / 2;
  grid.position.copy(new THREE.Vector3().setFromMatrixPosition(worldFromBase));
  scene.add(grid);

  function surfaceGeometry(s) {
    const g = new THREE.BufferGeometry();
    g.setAttribute('position', new THREE.Float32BufferAttribute(s.v, 3));
    g.setIndex(s.t);
    const flat = g.toNonIndexed();
    flat.computeVertexNormals();
    return flat;
  }

  // the arm: one group per link holding its hulls
  const armGroup = new THREE.Group();
  scene.add(armGroup);
  const linkMaterial = new THREE.MeshStandardMaterial({ color: 0xd9dce1, roughness: 0.65, metalness: 0.05, flatShading: true });
  const hitMaterial = new THREE.MeshStandardMaterial({ color: 0xe0332b, emissive: 0x5a0000, roughness: 0.5, flatShading: true });
  const linkGroups = R.links.map((l) => {
    const grp = new THREE.Group();
    grp.matrixAutoUpdate = false;
    grp.name = l.name;
    for (const h of l.hulls) {
      if (h.t.length === 0) continue;
      const mesh = new THREE.Mesh(surfaceGeometry(h), linkMaterial);
      mesh.userData.link = l.name;
      grp.add(mesh);
    }
    armGroup.add(grp);
    return grp;
  });
  const drawnLinks = linkGroups.filter((g) => g.children.length > 0).length;
  const drawnHulls = linkGroups.reduce((n, g) => n + g.children.length, 0);

  // body spheres (a point of radius 0 drawn at 4 mm)
  const sphereGeo = new THREE.SphereGeometry(1, 14, 10);
  const sphereMat = new THREE.MeshLambertMaterial({ color: 0x3b7dd8, transparent: true, opacity: 0.35, depthWrite: false });
  const spheres = new THREE.InstancedMesh(sphereGeo, sphereMat, Math.max(1, R.spheres.length));
  spheres.count = R.spheres.length;
  spheres.visible = false;
  spheres.frustumCulled = false;
  scene.add(spheres);

  // obstacles
  const obstacleGroup = new THREE.Group();
  scene.add(obstacleGroup);
  const palette = [0xc8a165, 0x8fa9c9, 0xb3c98f, 0xc98fb5, 0x9fc9c2, 0xd3b88c];
  const obstacles = D.obstacles.map((o, i) => {
    const grp = new THREE.Group();
    grp.matrixAutoUpdate = false;
    if (o.world_from_obstacle) grp.matrix.copy(mat(o.world_from_obstacle));
    const colour = palette[i % palette.length];
    const material = new THREE.MeshStandardMaterial({ color: colour, transparent: true, opacity: o.clipped ? 0.22 : 0.42, depthWrite: false, side: THREE.DoubleSide, roughness: 0.9 });
    const edgeMaterial = new THREE.LineBasicMaterial({ color: 0x6b5a3a, transparent: true, opacity: 0.6 });
    const entry = { name: o.name, group: grp, material, edgeMaterial, colour, mesh: null, edges: null };
    setObstacleSurface(entry, o);
    obstacleGroup.add(grp);
    return entry;
  });
  function setObstacleSurface(entry, s) {
    if (entry.mesh) { entry.group.remove(entry.mesh); entry.group.remove(entry.edges); }
    entry.mesh = null; entry.edges = null;
    if (!s.t || s.t.length === 0) return;
    const geo = surfaceGeometry(s);
    entry.mesh = new THREE.Mesh(geo, entry.material);
    entry.mesh.renderOrder = 2;
    entry.edges = new THREE.LineSegments(new THREE.EdgesGeometry(geo, 20), entry.edgeMaterial);
    entry.group.add(entry.mesh);
    entry.group.add(entry.edges);
  }
  const obstacleIndex = new Map(obstacles.map((o, i) => [o.name, i]));

  // the object path and its frames
  const traj = D.trajectory.map(mat);
  const pathGeo = new THREE.BufferGeometry().setFromPoints(traj.map((m) => new THREE.Vector3().setFromMatrixPosition(m)));
  const path = new THREE.Line(pathGeo, new THREE.LineBasicMaterial({ color: 0x7a3db8 }));
  scene.add(path);
  const frameGroup = new THREE.Group();
  scene.add(frameGroup);
  const nFrames = Math.min(traj.length, 8);
  for (let i = 0; i < nFrames; i++) {
    const k = nFrames === 1 ? 0 : Math.round((i * (traj.length - 1)) / (nFrames - 1));
    const ax = new THREE.AxesHelper(0.04);
    ax.matrixAutoUpdate = false;
    ax.matrix.copy(traj[k]);
    frameGroup.add(ax);
  }
  // the carried object ([object], or the one the grasps were made from), along the path
  const objectGroup = new THREE.Group();
  objectGroup.matrixAutoUpdate = false;
  if (D.object && D.object.v.length > 0) {
    if (D.object.t.length > 0) {
      objectGroup.add(new THREE.Mesh(surfaceGeometry(D.object),
        new THREE.MeshStandardMaterial({ color: 0xa77bd6, roughness: 0.6, flatShading: true })));
    } else {
      const g = new THREE.BufferGeometry();
      g.setAttribute('position', new THREE.Float32BufferAttribute(D.object.v, 3));
      objectGroup.add(new THREE.Points(g, new THREE.PointsMaterial({ color: 0x7a3db8, size: 0.003 })));
    }
  }
  for (const m of objectGroup.children) m.userData.colour = m.material.color.getHex();
  scene.add(objectGroup);
  const objectAxes = new THREE.AxesHelper(0.08);
  objectAxes.matrixAutoUpdate = false;
  scene.add(objectAxes);
  const ph = D.phases;
  function objectAt(k) {
    const i = Math.min(Math.max(k - ph.approach, 0), traj.length - 1);
    return traj[i];
  }
  function phaseOf(k) {
    if (k < ph.approach) return 'approach ' + (k + 1) + '/' + ph.approach;
    if (k < ph.approach + ph.trajectory) return 'sample ' + (k - ph.approach + 1) + '/' + ph.trajectory;
    return 'retreat ' + (k - ph.approach - ph.trajectory + 1) + '/' + ph.retreat;
  }

  // grasp glyphs at the first sample: palm bar, two fingers, a stem back along -z (TCP frame)
  const G = D.grasps;
  const nFeasible = G.filter((g) => g.feasible).length;
  const nFree = G.filter((g) => g.free === true).length;
  function glyphSegments(g) {
    const w = Math.min(g.width || D.gripper.max_width, D.gripper.max_width) / 2;
    const d = 0.045;
    return [[0, -w, -d], [0, w, -d], [0, -w, -d], [0, -w, 0], [0, w, -d], [0, w, 0], [0, 0, -d], [0, 0, -d - 0.035]];
  }
  const glyphPos = [];
  const glyphCol = [];
  const world0 = traj[0];
  const rankOf = new Array(G.length).fill(null);
  D.ranking.forEach((g, r) => { rankOf[g] = r; });
  function glyphColour(i) {
    const g = G[i];
    if (!g.feasible) return [0.6, 0.6, 0.6];
    if (g.free !== true) return [0.84, 0.15, 0.16];
    const s = Math.min(1, rankOf[i] / Math.max(1, nFree - 1));
    const c = new THREE.Color().setHSL(0.33, 0.75, 0.32 + 0.25 * (1 - s));
    return [c.r, c.g, c.b];
  }
  const v = new THREE.Vector3();
  G.forEach((g, i) => {
    const m = world0.clone().multiply(mat(g.object_from_tcp));
    const c = glyphColour(i);
    for (const p of glyphSegments(g)) {
      v.set(p[0], p[1], p[2]).applyMatrix4(m);
      glyphPos.push(v.x, v.y, v.z);
      glyphCol.push(c[0], c[1], c[2]);
    }
  });
  const glyphGeo = new THREE.BufferGeometry();
  glyphGeo.setAttribute('position', new THREE.Float32BufferAttribute(glyphPos, 3));
  glyphGeo.setAttribute('color', new THREE.Float32BufferAttribute(glyphCol, 3));
  const glyphs = new THREE.LineSegments(glyphGeo, new THREE.LineBasicMaterial({ vertexColors: true }));
  scene.add(glyphs);
  const selGlyph = new THREE.LineSegments(new THREE.BufferGeometry(), new THREE.LineBasicMaterial({ color: 0xf2b705, depthTest: false }));
  selGlyph.renderOrder = 5;
  scene.add(selGlyph);
  const hitMarker = new THREE.Mesh(new THREE.SphereGeometry(0.018, 16, 12), new THREE.MeshBasicMaterial({ color: 0xe0332b, depthTest: false }));
  hitMarker.renderOrder = 6;
  hitMarker.visible = false;
  scene.add(hitMarker);

  // ---------- state ----------
  const state = { selected: D.best !== null ? D.best : 0, step: 0, frame: 0, playing: false, playingFrames: false, liveRow: null, drawn: null };
  const frames = D.live ? D.live.frames : [];

  function setHighlight(on, g) {
    for (const grp of linkGroups) for (const m of grp.children) m.material = linkMaterial;
    for (const o of obstacles) { o.material.color.setHex(o.colour); o.material.emissive && o.material.emissive.setHex(0); }
    for (const m of objectGroup.children) if (m.material && m.material.color) m.material.color.setHex(m.userData.colour);
    if (!on || !g.first) return;
    const li = R.links.findIndex((l) => l.name === g.first.link);
    if (li >= 0) for (const m of linkGroups[li].children) m.material = hitMaterial;
    if (g.first.kind === 'self') {
      // the arm against itself: both links are drawn hit
      const lo = R.links.findIndex((l) => l.name === g.first.obstacle);
      if (lo >= 0) for (const m of linkGroups[lo].children) m.material = hitMaterial;
      return;
    }
    if (g.first.kind === 'object') {
      // the arm against the object it carries: the object is drawn hit
      for (const m of objectGroup.children) if (m.material && m.material.color) m.material.color.setHex(0xe0332b);
      return;
    }
    const oi = obstacleIndex.get(g.first.obstacle);
    if (oi !== undefined) { obstacles[oi].material.color.setHex(0xe0332b); obstacles[oi].material.emissive.setHex(0x400000); }
  }

  /** Pose everything for the selected grasp at the current step. */
  function pose() {
    const g = G[state.selected];
    const q = g ? jointsAt(state.selected, state.step, state.liveRow) : null;
    const obj = objectAt(state.step);
    objectAxes.matrix.copy(obj);
    objectGroup.matrix.copy(obj);
    objectGroup.matrixWorldNeedsUpdate = true;
    armGroup.visible = q !== null && $('showhulls').checked;
    state.drawn = null;
    if (q) {
      const links = fk(q);
      state.drawn = links;
      links.forEach((m, i) => { linkGroups[i].matrix.copy(m); linkGroups[i].matrixWorldNeedsUpdate = true; });
      const s = new THREE.Matrix4();
      R.spheres.forEach((sp, i) => {
        const r = Math.max(sp.radius, 0.004);
        s.makeScale(r, r, r).setPosition(sp.offset[0], sp.offset[1], sp.offset[2]);
        spheres.setMatrixAt(i, links[sp.link].clone().multiply(s));
      });
      spheres.instanceMatrix.needsUpdate = true;
    }
    spheres.visible = q !== null && $('showspheres').checked;
    const hit = g && g.first && g.first.step === state.step;
    setHighlight(hit, g);
    if (g && g.first && q) {
      const qh = jointsAt(state.selected, g.first.step, state.liveRow);
      const li = R.links.findIndex((l) => l.name === g.first.link);
      if (qh && li >= 0) {
        hitMarker.position.setFromMatrixPosition(fk(qh)[li]);
        hitMarker.visible = true;
      } else hitMarker.visible = false;
    } else hitMarker.visible = false;
    $('steplabel').textContent = (state.step + 1) + '/' + steps + ' ' + phaseOf(state.step);
    $('step').value = state.step;
    requestRender();
  }

  function fmt(x, p) { return x === null || x === undefined ? '-' : Number(x).toFixed(p); }
  function reasonText(g) {
    if (!g.feasible) return g.reason || 'infeasible';
    if (g.first) return (g.first.phase === 'trajectory' ? 'sample ' : g.first.phase + ' ') + g.first.phase_step + ': ' + g.first.link + ' / ' + (g.first.kind === 'self' ? 'itself: ' : g.first.kind === 'object' ? 'the carried ' : '') + g.first.obstacle;
    return '';
  }

  function describe() {
    const g = G[state.selected];
    const el = $('selected');
    if (!g) { el.textContent = 'no grasps'; return; }
    const how = state.liveRow !== null ? 'full (live: this frame\u2019s best)' : embedding(state.selected);
    let text = '<b>#' + g.number + ' ' + escapeHtml(g.name) + '</b>';
    text += g.rank ? ' \u2014 rank ' + g.rank : '';
    if (!g.feasible) text += ' \u2014 <span class="bad">infeasible</span>: ' + escapeHtml(g.reason || '');
    else if (D.live) {
      // a live page: this frame's verdict; the collision details are the scene's own placement
      const free = liveFree(state.selected, g.free);
      text += ' \u2014 J = ' + fmt(liveCost(state.selected, g.cost), 4) + (D.live.costs_embedded ? ' this frame, ' : ' at the start, ') +
        (free ? '<span class="good">collision-free</span>' : '<span class="bad">collides</span>');
      if (g.first) text += '<br>at the start: first collision ' + escapeHtml(reasonText(g)) + ' (step ' + (g.first.step + 1) + ')';
    } else {
      text += ' \u2014 J = ' + fmt(g.cost, 4) + (g.free ? ' <span class="good">collision-free</span>' : ' <span class="bad">collides</span> at ' + g.colliding + ' step(s)');
      if (g.clearance !== null && g.clearance !== undefined) text += ', clearance \u2265 ' + fmt(g.clearance, 4) + ' m';
      if (g.first) text += '<br>first collision: ' + escapeHtml(reasonText(g)) + ' (step ' + (g.first.step + 1) + ')';
    }
    text += '<br>motion: ' + (how === 'full' || (how && how.startsWith('full')) ? how + ', every step' : how === 'keyframes' ? 'sampled at ' + J.keyframes.steps.length + ' steps, interpolated between them (re-run with a larger --html-full for every step)' : 'none (infeasible)');
    el.innerHTML = text;
    $('tocollision').disabled = !(g.first);
  }
  function shorten(s, n) { return s.length > n ? s.slice(0, n - 1) + '\u2026' : s; }
  function escapeHtml(s) { return String(s).replace(/[&<>"]/g, (c) => ({ '&': '&amp;', '<': '&lt;', '>': '&gt;', '"': '&quot;' }[c])); }

  // the grasp glyph of the selection
  function selectGlyph() {
    const g = G[state.selected];
    if (!g) return;
    const m = world0.clone().multiply(mat(g.object_from_tcp));
    const pts = glyphSegments(g).map((p) => new THREE.Vector3(p[0], p[1], p[2]).applyMatrix4(m));
    selGlyph.geometry.dispose();
    selGlyph.geometry = new THREE.BufferGeometry().setFromPoints(pts);
  }

  // ---------- table ----------
  const order = D.ranking.slice();
  G.forEach((g, i) => { if (!g.feasible) order.push(i); });
  let shown = 0;
  const PAGE = 200;
  const rowEls = new Map();
  function addRows() {
    const body = $('rows');
    const frag = document.createDocumentFragment();
    const end = Math.min(order.length, shown + PAGE);
    for (let k = shown; k < end; k++) {
      const i = order[k];
      const g = G[i];
      const tr = document.createElement('tr');
      tr.className = 'g ' + (!g.feasible ? 'inf' : g.free ? 'free' : 'coll');
      tr.dataset.grasp = String(g.number);
      tr.innerHTML = '<td>' + (g.rank || '') + '</td><td>' + g.number + '</td><td class="l">' + escapeHtml(g.name) + '</td><td>' + fmt(g.cost, 3) +
        '</td><td class="f">' + (g.feasible ? (g.free ? 'yes' : 'no') : '') + '</td><td>' + fmt(g.clearance, 4) + '</td><td class="reason" title="' + escapeHtml(reasonText(g)) + '">' + escapeHtml(shorten(reasonText(g), 90)) + '</td>';
      tr.addEventListener('click', () => select(i, true));
      frag.appendChild(tr);
      rowEls.set(i, tr);
    }
    body.appendChild(frag);
    shown = end;
    const more = $('more');
    more.hidden = shown >= order.length;
    more.textContent = 'show ' + Math.min(PAGE, order.length - shown) + ' more of ' + (order.length - shown);
  }
  $('more').addEventListener('click', addRows);
  addRows();

  function select(i, byUser) {
    if (i < 0 || i >= G.length) return false;
    if (byUser && D.live) $('follow').checked = false;
    if (byUser) state.liveRow = null;
    const old = rowEls.get(state.selected);
    if (old) old.classList.remove('sel');
    state.selected = i;
    while (!rowEls.has(i) && shown < order.length) addRows();
    const tr = rowEls.get(i);
    if (tr) { tr.classList.add('sel'); if (byUser === 'scroll') tr.scrollIntoView({ block: 'nearest' }); }
    selectGlyph();
    describe();
    pose();
    return true;
  }

  // ---------- live frames ----------
  function setFrame(f) {
    if (!D.live || frames.length === 0) return;
    f = Math.max(0, Math.min(frames.length - 1, f));
    state.frame = f;
    // replay the moves up to frame f (each frame changes only what it names)
    obstacles.forEach((o, i) => { o.group.matrix.copy(mat(D.obstacles[i].world_from_obstacle)); setObstacleSurfaceIfChanged(o, i, null); });
    for (let k = 0; k <= f; k++) {
      for (const [idx, mv] of Object.entries(frames[k].moves)) {
        const o = obstacles[Number(idx)];
        if (mv.pose) { o.group.matrix.copy(mat(mv.pose)); setObstacleSurfaceIfChanged(o, Number(idx), null); }
        else if (mv.surface) { o.group.matrix.identity(); setObstacleSurfaceIfChanged(o, Number(idx), mv.surface); }
      }
    }
    obstacles.forEach((o) => { o.group.matrixWorldNeedsUpdate = true; });
    const fr = frames[f];
    $('frame').value = f;
    $('framelabel').textContent = 'frame ' + (f + 1) + '/' + frames.length + ', t = ' + fr.t.toFixed(3) + ' s, ' + fr.free + ' free' +
      (fr.best !== null ? ', best #' + G[fr.best].number + ' J = ' + fmt(fr.best_cost, 3) : ', none feasible');
    if ($('follow').checked && fr.best !== null) {
      state.liveRow = fr.best_row;
      select(fr.best, false);
    } else requestRender();
    updateLiveCosts();
  }
  function setObstacleSurfaceIfChanged(o, i, surface) {
    const want = surface || D.obstacles[i];
    if (o.current !== want) { setObstacleSurface(o, want); o.current = want; }
  }
  /** Grasp i's cost in the current live frame (when embedded), else `fallback`. */
  function liveCost(i, fallback) {
    if (!D.live || !D.live.costs_embedded || frames.length === 0) return fallback;
    const c = f32(frames[state.frame].costs)[i];
    return Number.isNaN(c) ? null : c;
  }
  function liveFree(i, fallback) {
    if (!D.live || !D.live.costs_embedded || frames.length === 0) return fallback;
    return frames[state.frame].free_flags[i] === '1';
  }
  function updateLiveCosts() {
    if (!D.live || !D.live.costs_embedded) return;
    const c = f32(frames[state.frame].costs);
    for (const [i, tr] of rowEls) {
      const cell = tr.children[3];
      cell.textContent = Number.isNaN(c[i]) ? '-' : c[i].toFixed(3);
      const flag = frames[state.frame].free_flags[i];
      tr.children[4].textContent = flag === '1' ? 'yes' : flag === '0' ? 'no' : '';
      tr.className = 'g ' + (flag === '1' ? 'free' : flag === '0' ? 'coll' : 'inf') + (i === state.selected ? ' sel' : '');
    }
  }

  // ---------- rendering ----------
  let dirty = true;
  function requestRender() { dirty = true; }
  function resize() {
    const w = view.clientWidth || 800;
    const h = view.clientHeight || 600;
    renderer.setSize(w, h, false);
    camera.aspect = w / h;
    camera.updateProjectionMatrix();
    requestRender();
  }
  window.addEventListener('resize', resize);
  controls.addEventListener('change', requestRender);
  let last = 0;
  let frameCount = 0;
  function loop(t) {
    requestAnimationFrame(loop);
    if (state.playing && t - last > 40) {
      last = t;
      state.step = (state.step + 1) % Math.max(steps, 1);
      pose();
    }
    if (state.playingFrames && t - last > 120) {
      last = t;
      setFrame((state.frame + 1) % frames.length);
    }
    if (dirty) {
      dirty = false;
      renderer.render(scene, camera);
      frameCount++;
    }
  }

  // frame the camera on everything drawn
  function home() {
    const box = new THREE.Vector3(Infinity, Infinity, Infinity);
    const hi = new THREE.Vector3(-Infinity, -Infinity, -Infinity);
    const add = (p) => { box.min(p); hi.max(p); };
    add(new THREE.Vector3().setFromMatrixPosition(worldFromBase));
    traj.forEach((m) => add(new THREE.Vector3().setFromMatrixPosition(m)));
    if (state.drawn) state.drawn.forEach((m) => add(new THREE.Vector3().setFromMatrixPosition(m)));
    // bounded obstacles where they start, and wherever a live track takes them
    D.obstacles.forEach((o, i) => {
      if (o.clipped) return;
      const w = o.world_from_obstacle ? mat(o.world_from_obstacle) : new THREE.Matrix4();
      for (let k = 0; k < o.v.length; k += 3) add(new THREE.Vector3(o.v[k], o.v[k + 1], o.v[k + 2]).applyMatrix4(w));
      for (const f of frames) {
        const mv = f.moves[i];
        if (mv && mv.pose) add(new THREE.Vector3().setFromMatrixPosition(mat(mv.pose)));
      }
    });
    const c = box.clone().add(hi).multiplyScalar(0.5);
    const size = Math.max(hi.clone().sub(box).length(), 0.5);
    controls.target.copy(c);
    camera.position.copy(c).add(new THREE.Vector3(1.1, -1.5, 0.9).normalize().multiplyScalar(size * 1.5));
    camera.near = size / 100;
    camera.far = size * 20;
    camera.updateProjectionMatrix();
    controls.update();
  }

  // ---------- controls ----------
  $('step').max = Math.max(steps - 1, 0);
  $('step').addEventListener('input', (e) => { state.step = Number(e.target.value); pose(); });
  $('play').addEventListener('click', () => {
    state.playing = !state.playing;
    $('play').innerHTML = state.playing ? '&#10073;&#10073; pause' : '&#9654; play';
  });
  $('tocollision').addEventListener('click', () => {
    const g = G[state.selected];
    if (g && g.first) { state.playing = false; $('play').innerHTML = '&#9654; play'; state.step = g.first.step; pose(); }
  });
  for (const id of ['showhulls', 'showspheres']) $(id).addEventListener('change', pose);
  $('showobstacles').addEventListener('change', (e) => { obstacleGroup.visible = e.target.checked; requestRender(); });
  $('showglyphs').addEventListener('change', (e) => { glyphs.visible = e.target.checked; selGlyph.visible = e.target.checked; requestRender(); });
  $('showframes').addEventListener('change', (e) => { frameGroup.visible = e.target.checked; path.visible = e.target.checked; objectAxes.visible = e.target.checked; objectGroup.visible = e.target.checked; requestRender(); });
  if (D.live) {
    $('liverow').hidden = false;
    $('frame').max = Math.max(frames.length - 1, 0);
    $('frame').addEventListener('input', (e) => setFrame(Number(e.target.value)));
    $('playframes').addEventListener('click', () => {
      state.playingFrames = !state.playingFrames;
      $('playframes').innerHTML = state.playingFrames ? '&#10073;&#10073; frames' : '&#9654; frames';
    });
    $('follow').addEventListener('change', () => setFrame(state.frame));
  }
  $('warn').textContent = (D.warnings || []).join(' \u2022 ');
  $('overlay').innerHTML = '<b>' + escapeHtml(D.title) + '</b> \u2014 ' + G.length + ' grasps (' + nFeasible + ' feasible, ' + nFree + ' collision-free), ' +
    D.obstacles.length + ' obstacles, ' + R.spheres.length + ' body spheres; cost by ' + escapeHtml(D.backend) + (D.live ? '; live track of ' + frames.length + ' frames' : '');

  resize();
  select(state.selected, false);
  if (D.live) setFrame(0);
  home();
  requestAnimationFrame(loop);

  // ---------- the hook for scripts and tests ----------
  window.postgraspViewer = {
    ready: true,
    summary() {
      return {
        kind: D.kind, title: D.title, links: drawnLinks, hulls: drawnHulls, link_frames: R.links.length,
        obstacles: obstacles.length, obstacle_meshes: obstacles.filter((o) => o.mesh).length,
        object: objectGroup.children.length > 0,
        grasps: G.length, feasible: nFeasible, free: nFree, spheres: R.spheres.length,
        selected: G[state.selected] ? G[state.selected].number : null, step: state.step, steps,
        frame: state.frame, frames: frames.length, rows_shown: shown, embedding: embedding(state.selected),
        rendered_frames: frameCount,
      };
    },
    /** Select grasp `number` (1-based, as in the report). */
    select(number) { return select(number - 1, 'scroll'); },
    setStep(k) { state.step = Math.max(0, Math.min(steps - 1, k)); pose(); return state.step; },
    setFrame(f) { setFrame(f); return state.frame; },
    /** world_from_link of every link (row-major 3x4) for grasp `number` at step k, as drawn. */
    linkPoses(number, k) {
      const q = jointsAt(number - 1, k);
      return q ? fk(q).map(rows12) : null;
    },
    /** The joint vector the page holds for grasp `number` at step k. */
    joints(number, k) { return jointsAt(number - 1, k); },
    /** The links and obstacles drawn highlighted now. */
    highlighted() {
      const links = linkGroups.filter((g) => g.children.some((m) => m.material === hitMaterial)).map((g) => g.name);
      const obs = obstacles.filter((o) => o.material.color.getHex() === 0xe0332b).map((o) => o.name);
      const object = objectGroup.children.some((m) => m.material && m.material.color && m.material.color.getHex() === 0xe0332b);
      return { links, obstacles: obs, object };
    },
    obstacleNames() { return obstacles.map((o) => o.name); },
    /** world_from_obstacle (row-major 3x4) as drawn now. */
    obstacleWorld(name) { const i = obstacleIndex.get(name); return i === undefined ? null : rows12(obstacles[i].group.matrix); },
    render() { renderer.render(scene, camera); frameCount++; return frameCount; },
  };
})();
