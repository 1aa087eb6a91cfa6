// rolling.js: numbers over a sliding time window (ms timestamps from performance.now()).
// rate(): events per second; sumRate(): summed values per second; mean(): mean value.
// Single-threaded.

export class Rolling {
  constructor(windowMs) {
    this.windowMs = windowMs;
    this.items = [];  // [t, value], oldest first
    this.start = performance.now();
  }
  add(t, value) { this.items.push([t, value]); this.prune(t); }
  prune(now) {
    let i = 0;
    while (i < this.items.length && now - this.items[i][0] > this.windowMs) i++;
    if (i) this.items.splice(0, i);
  }
  span(now) { return Math.min(this.windowMs, Math.max(now - this.start, 1)) / 1000; }
  rate(now) { this.prune(now); return this.items.length / this.span(now); }
  sumRate(now) { this.prune(now); return this.items.reduce((s, x) => s + x[1], 0) / this.span(now); }
  mean(now) {
    this.prune(now);
    return this.items.length ? this.items.reduce((s, x) => s + x[1], 0) / this.items.length : NaN;
  }
}
