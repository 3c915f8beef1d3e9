// The map canvas: floor plan (GetMap), plan rows (GetPlan), coverage (GetCoverage) and the
// cart's pose with its 95 % uncertainty ellipse. World frame in metres, +y up on screen.

// chi-square quantile for 95 % with 2 degrees of freedom.
const CHI2_95_2D = 5.991464547107979;

// Semi-axes (a >= b) and the angle of a's axis of the 95 % ellipse of a 2x2 covariance
// [[sxx, sxy], [sxy, syy]].
export function ellipse95(sxx, sxy, syy) {
  const tr = sxx + syy;
  const det = sxx * syy - sxy * sxy;
  const disc = Math.sqrt(Math.max(0, (tr * tr) / 4 - det));
  const l1 = Math.max(0, tr / 2 + disc);
  const l2 = Math.max(0, tr / 2 - disc);
  const angle = 0.5 * Math.atan2(2 * sxy, sxx - syy);
  return { a: Math.sqrt(CHI2_95_2D * l1), b: Math.sqrt(CHI2_95_2D * l2), angle };
}

export function decodeBase64(s) {
  if (!s) return new Uint8Array(0);
  const bin = atob(s);
  const out = new Uint8Array(bin.length);
  for (let i = 0; i < bin.length; i++) out[i] = bin.charCodeAt(i);
  return out;
}

function polygonPoints(poly) {
  const xy = (poly && poly.xy) || [];
  const pts = [];
  for (let i = 0; i + 1 < xy.length; i += 2) pts.push([xy[i], xy[i + 1]]);
  return pts;
}

function insidePolygon(pts, x, y) {
  let inside = false;
  for (let i = 0, j = pts.length - 1; i < pts.length; j = i++) {
    const [xi, yi] = pts[i], [xj, yj] = pts[j];
    if ((yi > y) !== (yj > y) && x < ((xj - xi) * (y - yi)) / (yj - yi) + xi) inside = !inside;
  }
  return inside;
}

// A Coverage cell of 255 lies outside the walkable region (soi-cartd's compact coverage:
// min(count, 254) for walkable cells).
export const NOT_WALKABLE = 255;

// The covered share of the floor: walkable cells with at least one frame over the walkable
// cells. Without 255 cells, walkable is judged from the map (centre inside the walkable outline,
// outside every obstacle), or every cell without a map.
export function coverageFraction(cov, map) {
  const w = cov.width || 0, h = cov.height || 0, cell = cov.cellM || 0;
  const counts = decodeBase64(cov.counts);
  if (!(w > 0 && h > 0 && cell > 0) || counts.length < w * h) return 0;
  if (counts.includes(NOT_WALKABLE)) {
    let floor = 0, covered = 0;
    for (let k = 0; k < w * h; k++) {
      if (counts[k] === NOT_WALKABLE) continue;
      floor++;
      if (counts[k] > 0) covered++;
    }
    return floor ? covered / floor : 0;
  }
  const walk = map ? polygonPoints(map.walkable) : [];
  const holes = map ? (map.obstacles || []).map(polygonPoints).filter((p) => p.length > 2) : [];
  let floor = 0, covered = 0;
  for (let j = 0; j < h; j++) {
    const y = (cov.originY || 0) + (j + 0.5) * cell;
    for (let i = 0; i < w; i++) {
      const n = counts[j * w + i];
      if (walk.length > 2) {
        const x = (cov.originX || 0) + (i + 0.5) * cell;
        if (!insidePolygon(walk, x, y) || holes.some((p) => insidePolygon(p, x, y))) {
          continue;
        }
      }
      floor++;
      if (n > 0) covered++;
    }
  }
  return floor ? covered / floor : 0;
}

export class MapView {
  constructor(canvas) {
    this.canvas = canvas;
    this.map = null;
    this.plan = null;
    this.coverage = null;
    this.coverageImage = null;
    this.status = null;
    this.follow = false;
    this.view = null; // {cx, cy, scale}
    this.bounds = null;
    this.dpr = 1;
    const ro = new ResizeObserver(() => this.resize());
    ro.observe(canvas);
    this.resize();
  }

  resize() {
    const r = this.canvas.getBoundingClientRect();
    this.dpr = window.devicePixelRatio || 1;
    const w = Math.max(1, Math.round(r.width * this.dpr));
    const h = Math.max(1, Math.round(r.height * this.dpr));
    if (this.canvas.width !== w || this.canvas.height !== h) {
      this.canvas.width = w;
      this.canvas.height = h;
    }
    if (!this.follow) this.fit();
    this.draw();
  }

  setMap(map) {
    this.map = map || {};
    const xs = [], ys = [];
    for (const w of this.map.walls || []) {
      xs.push(w.x0 || 0, w.x1 || 0);
      ys.push(w.y0 || 0, w.y1 || 0);
    }
    for (const [x, y] of polygonPoints(this.map.walkable)) { xs.push(x); ys.push(y); }
    for (const f of this.map.fiducials || []) { xs.push(f.x || 0); ys.push(f.y || 0); }
    this.bounds = xs.length
      ? { x0: Math.min(...xs), x1: Math.max(...xs), y0: Math.min(...ys), y1: Math.max(...ys) }
      : null;
    this.fit();
    this.draw();
  }

  setPlan(plan) { this.plan = plan; this.draw(); }

  setCoverage(cov) {
    this.coverage = cov;
    this.coverageImage = null;
    const w = cov.width || 0, h = cov.height || 0;
    const counts = decodeBase64(cov.counts);
    if (w > 0 && h > 0 && counts.length >= w * h) {
      const c = new OffscreenCanvas(w, h);
      const ctx = c.getContext('2d');
      const img = ctx.createImageData(w, h);
      // Row-major from the origin (world +y up): canvas row 0 is the top, so flip rows.
      for (let j = 0; j < h; j++) {
        for (let i = 0; i < w; i++) {
          const n = counts[j * w + i];
          const o = ((h - 1 - j) * w + i) * 4;
          if (n === 0 || n === NOT_WALKABLE) { img.data[o + 3] = 0; continue; }
          const t = Math.min(1, n / 8);
          img.data[o] = Math.round(40 + 215 * t);
          img.data[o + 1] = Math.round(200 - 120 * t);
          img.data[o + 2] = Math.round(80 * (1 - t));
          img.data[o + 3] = 150;
        }
      }
      ctx.putImageData(img, 0, 0);
      this.coverageImage = c;
    }
    this.draw();
  }

  setStatus(st) {
    this.status = st;
    if (this.follow && st && st.pose) {
      if (!this.view) this.fit();
      this.view.cx = st.pose.x || 0;
      this.view.cy = st.pose.y || 0;
    }
    this.draw();
  }

  setFollow(on) { this.follow = on; if (!on) this.fit(); this.draw(); }

  fit() {
    const W = this.canvas.width, H = this.canvas.height;
    const b = this.bounds || { x0: -5, x1: 5, y0: -5, y1: 5 };
    const bw = Math.max(0.5, b.x1 - b.x0), bh = Math.max(0.5, b.y1 - b.y0);
    const scale = 0.94 * Math.min(W / bw, H / bh);
    this.view = { cx: (b.x0 + b.x1) / 2, cy: (b.y0 + b.y1) / 2, scale };
  }

  // World (metres) to canvas pixels.
  toCanvas(x, y) {
    const v = this.view;
    return [this.canvas.width / 2 + (x - v.cx) * v.scale, this.canvas.height / 2 - (y - v.cy) * v.scale];
  }

  draw() {
    const ctx = this.canvas.getContext('2d');
    if (!ctx || !this.view) return;
    const W = this.canvas.width, H = this.canvas.height, s = this.view.scale, px = this.dpr;
    ctx.setTransform(1, 0, 0, 1, 0, 0);
    ctx.fillStyle = '#0d1117';
    ctx.fillRect(0, 0, W, H);
    const T = (x, y) => this.toCanvas(x, y);
    const path = (pts) => {
      ctx.beginPath();
      pts.forEach(([x, y], i) => { const [u, v] = T(x, y); if (i) ctx.lineTo(u, v); else ctx.moveTo(u, v); });
      ctx.closePath();
    };
    const m = this.map;
    if (m) {
      const walk = polygonPoints(m.walkable);
      if (walk.length > 2) {
        path(walk);
        ctx.fillStyle = '#1f2a36';
        ctx.fill();
        ctx.strokeStyle = '#3f6e9a';
        ctx.lineWidth = 1.5 * px;
        ctx.stroke();
      }
      for (const o of m.obstacles || []) {
        const pts = polygonPoints(o);
        if (pts.length < 3) continue;
        path(pts);
        ctx.fillStyle = '#4a3b2a';
        ctx.fill();
        ctx.strokeStyle = '#a07a4a';
        ctx.lineWidth = 1 * px;
        ctx.stroke();
      }
    }
    // Coverage heat map under the plan and walls.
    const cov = this.coverage;
    if (cov && this.coverageImage) {
      const cell = cov.cellM || 0;
      const [u0, v1] = T(cov.originX || 0, (cov.originY || 0) + cell * cov.height);
      ctx.imageSmoothingEnabled = false;
      ctx.drawImage(this.coverageImage, u0, v1, cell * cov.width * s, cell * cov.height * s);
    }
    if (this.plan && this.plan.rows) {
      ctx.strokeStyle = 'rgba(120, 180, 255, 0.55)';
      ctx.lineWidth = 1 * px;
      ctx.setLineDash([4 * px, 3 * px]);
      ctx.beginPath();
      let prev = null;
      for (const r of this.plan.rows) {
        const a = T(r.x0 || 0, r.y0 || 0), b = T(r.x1 || 0, r.y1 || 0);
        if (prev) { ctx.moveTo(prev[0], prev[1]); ctx.lineTo(a[0], a[1]); }
        ctx.moveTo(a[0], a[1]);
        ctx.lineTo(b[0], b[1]);
        prev = b;
      }
      ctx.stroke();
      ctx.setLineDash([]);
    }
    if (m) {
      ctx.strokeStyle = '#d0d7de';
      ctx.lineWidth = 3 * px;
      ctx.lineCap = 'round';
      ctx.beginPath();
      for (const w of m.walls || []) {
        const a = T(w.x0 || 0, w.y0 || 0), b = T(w.x1 || 0, w.y1 || 0);
        ctx.moveTo(a[0], a[1]);
        ctx.lineTo(b[0], b[1]);
      }
      ctx.stroke();
      const visible = new Set((this.status && this.status.visibleFiducials) || []);
      for (const f of m.fiducials || []) {
        const [u, v] = T(f.x || 0, f.y || 0);
        const on = visible.has(f.id || 0);
        const r = Math.max(3 * px, ((f.sizeM || 0.1) / 2) * s);
        ctx.fillStyle = on ? '#ffd60a' : '#6e7781';
        ctx.fillRect(u - r, v - r, 2 * r, 2 * r);
        const yaw = f.yaw || 0;
        ctx.strokeStyle = on ? '#ffd60a' : '#6e7781';
        ctx.lineWidth = 1.5 * px;
        ctx.beginPath();
        ctx.moveTo(u, v);
        ctx.lineTo(u + Math.cos(yaw) * 3 * r, v - Math.sin(yaw) * 3 * r);
        ctx.stroke();
        if (on) {
          ctx.strokeStyle = '#ffd60a';
          ctx.beginPath();
          ctx.arc(u, v, r + 4 * px, 0, 2 * Math.PI);
          ctx.stroke();
        }
      }
    }
    const st = this.status;
    if (st && st.pose) {
      const p = st.pose;
      const x = p.x || 0, y = p.y || 0, th = p.theta || 0;
      const [u, v] = T(x, y);
      const c = p.covariance || [];
      if (c.length >= 5) {
        const e = ellipse95(c[0] || 0, c[1] || 0, c[4] || 0);
        ctx.strokeStyle = 'rgba(88, 166, 255, 0.9)';
        ctx.fillStyle = 'rgba(88, 166, 255, 0.18)';
        ctx.lineWidth = 1.5 * px;
        ctx.beginPath();
        // Screen y is flipped, so the angle turns the other way.
        ctx.ellipse(u, v, Math.max(1, e.a * s), Math.max(1, e.b * s), -e.angle, 0, 2 * Math.PI);
        ctx.fill();
        ctx.stroke();
      }
      const L = Math.max(10 * px, 0.35 * s);
      const pt = (dx, dy) => [u + (Math.cos(th) * dx - Math.sin(th) * dy) * L,
        v - (Math.sin(th) * dx + Math.cos(th) * dy) * L];
      const tri = [pt(0.6, 0), pt(-0.4, 0.35), pt(-0.4, -0.35)];
      ctx.beginPath();
      tri.forEach(([a, b], i) => (i ? ctx.lineTo(a, b) : ctx.moveTo(a, b)));
      ctx.closePath();
      ctx.fillStyle = st.poseSource === 'POSE_SOURCE_FIDUCIALS' ? '#2ea043' : '#d29922';
      ctx.fill();
      ctx.strokeStyle = '#fff';
      ctx.lineWidth = 1.5 * px;
      ctx.stroke();
    }
  }
}
