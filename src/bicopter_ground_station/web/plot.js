// Strip charts on a canvas: one chart per quantity, several series, a moving time window.
// Points are [t (s, the samples' header stamps), value]; the window ends at the newest sample.
'use strict';

class StripChart {
  /**
   * @param {HTMLCanvasElement} canvas
   * @param {{title: string, unit: string, window?: number, minSpan?: number,
   *          series: {label: string, color: string}[]}} opts
   */
  constructor(canvas, opts) {
    this.canvas = canvas;
    this.title = opts.title;
    this.unit = opts.unit;
    this.window = opts.window || 10;       // seconds shown
    this.minSpan = opts.minSpan || 1;      // smallest y range, in the chart's unit
    this.series = opts.series.map(s => ({...s, t: [], v: []}));
    this.dirty = true;
    this.points = 0;                       // points received, for tests (data-points)
  }

  /** Forget every point (e.g. when the sign convention changes). */
  clear() {
    for (const s of this.series) { s.t.length = 0; s.v.length = 0; s.active = false; }
    this.dirty = true;
  }

  /** Append one point to series i; a stamp going backwards (restart, replay) clears it. A
   *  series never holds more than 1.5 windows of points. */
  add(i, t, v) {
    const s = this.series[i];
    if (v === null || v === undefined || !isFinite(v) || !isFinite(t)) return;
    const n = s.t.length;
    if (n && t < s.t[n - 1]) { s.t.length = 0; s.v.length = 0; }
    if (n && t === s.t[s.t.length - 1]) return;
    s.t.push(t); s.v.push(v);
    s.active = true;
    this.points += 1;
    this.dirty = true;
    // Trimmed here, not only when drawn: a hidden tab gets no animation frames but keeps
    // receiving points. In batches (past 1.5 windows, back to 1.2): amortised O(1) a point.
    if (t - s.t[0] > this.window * 1.5) this._trim(t);
  }

  _trim(tEnd) {
    const tStart = tEnd - this.window * 1.2;
    for (const s of this.series) {
      let k = 0;
      while (k < s.t.length && s.t[k] < tStart) k++;
      if (k) { s.t.splice(0, k); s.v.splice(0, k); }
    }
  }

  draw() {
    if (!this.dirty) return;
    this.dirty = false;
    this.canvas.dataset.points = String(this.points);
    const c = this.canvas, dpr = window.devicePixelRatio || 1;
    const w = c.clientWidth, h = c.clientHeight;
    if (c.width !== Math.round(w * dpr) || c.height !== Math.round(h * dpr)) {
      c.width = Math.round(w * dpr); c.height = Math.round(h * dpr);
    }
    const g = c.getContext('2d');
    g.setTransform(dpr, 0, 0, dpr, 0, 0);
    g.clearRect(0, 0, w, h);
    let tEnd = -Infinity;
    for (const s of this.series) if (s.t.length) tEnd = Math.max(tEnd, s.t[s.t.length - 1]);
    const L = 46, R = 8, T = 20, B = 18, pw = w - L - R, ph = h - T - B;
    g.font = '11px system-ui, sans-serif';
    g.fillStyle = '#d8dee9';
    const title = `${this.title} [${this.unit}]`;
    g.fillText(title, L, 13);
    const legendX = L + g.measureText(title).width + 14;
    if (!isFinite(tEnd)) {
      g.fillStyle = '#7b8696'; g.fillText('no data', L + pw / 2 - 20, T + ph / 2);
      return;
    }
    this._trim(tEnd);
    let tFirst = tEnd;
    for (const s of this.series) if (s.t.length) tFirst = Math.min(tFirst, s.t[0]);
    this.canvas.dataset.span = (tEnd - tFirst).toFixed(2);  // seconds of data held (for tools)
    const t0 = tEnd - this.window;
    let lo = Infinity, hi = -Infinity;
    for (const s of this.series) for (let k = 0; k < s.t.length; k++) {
      if (s.t[k] < t0) continue;
      lo = Math.min(lo, s.v[k]); hi = Math.max(hi, s.v[k]);
    }
    if (!isFinite(lo)) { lo = -1; hi = 1; }
    if (hi - lo < this.minSpan) { const m = (hi + lo) / 2; lo = m - this.minSpan / 2; hi = m + this.minSpan / 2; }
    const pad = (hi - lo) * 0.08; lo -= pad; hi += pad;
    const X = t => L + (t - t0) / this.window * pw;
    const Y = v => T + (hi - v) / (hi - lo) * ph;
    // grid and labels
    g.strokeStyle = '#2a3240'; g.lineWidth = 1; g.fillStyle = '#7b8696';
    const step = niceStep((hi - lo) / 4);
    for (let v = Math.ceil(lo / step) * step; v <= hi; v += step) {
      g.beginPath(); g.moveTo(L, Y(v)); g.lineTo(L + pw, Y(v)); g.stroke();
      g.fillText(fmt(v, step), 2, Y(v) + 4);
    }
    for (let k = 0; k <= this.window; k += Math.max(1, Math.round(this.window / 5))) {
      const x = X(tEnd - k);
      g.beginPath(); g.moveTo(x, T); g.lineTo(x, T + ph); g.stroke();
      g.fillText(k ? `-${k}s` : 'now', x - 10, h - 4);
    }
    // series
    let lx = legendX;
    for (const s of this.series) {
      if (!s.active) continue;
      g.strokeStyle = s.color; g.lineWidth = 1.5; g.beginPath();
      let started = false;
      for (let k = 0; k < s.t.length; k++) {
        if (s.t[k] < t0 - 0.5) continue;
        const x = X(s.t[k]), y = Y(s.v[k]);
        if (started) g.lineTo(x, y); else { g.moveTo(x, y); started = true; }
      }
      g.stroke();
      g.fillStyle = s.color; g.fillText(s.label, lx, 13); lx += g.measureText(s.label).width + 12;
    }
  }
}

function niceStep(raw) {
  const p = Math.pow(10, Math.floor(Math.log10(raw || 1)));
  const m = raw / p;
  return (m < 1.5 ? 1 : m < 3.5 ? 2 : m < 7.5 ? 5 : 10) * p;
}

function fmt(v, step) {
  const d = step >= 1 ? 0 : Math.min(4, Math.ceil(-Math.log10(step)));
  return (Math.abs(v) < step / 1e6 ? 0 : v).toFixed(d);
}
