// rolling.js: numbers over a sliding time window (ms timestamps from performance.now()).
// Rolling: rate(): events per second; sumRate(): summed values per second; mean(): mean value.
// RateGate: lets events through at most once a period on average, from a loop that ticks
// several times a period with jitter. Single-threaded.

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

// A gate polled on each tick of a loop that ticks several times a period: open(now) says whether
// an event may go now, and pass(now) records one that went. Events keep to a schedule of one a
// `periodMs`; a tick up to `slackMs` before its slot (timer jitter) still passes rather than
// waiting a whole tick more, and the first event after an idle spell opens a new schedule.
// Never more than one event a period on average: n events span at least (n - 1) periods less
// the slack.
export class RateGate {
  constructor(periodMs, slackMs) {
    this.periodMs = periodMs;
    this.slackMs = Math.min(Math.max(slackMs, 0), periodMs);
    this.next = -Infinity;  // the earliest time the next event may go
  }
  open(now) { return now >= this.next; }
  pass(now) {
    this.next = Math.max(this.next + this.periodMs, now + this.periodMs - this.slackMs);
  }
}
