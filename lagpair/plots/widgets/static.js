// Kernel-free explorers of lagpair (lagpair/widgets/static.py builds the data; this file only scales and draws).
// window.lagpairStatic.mount(uid, kind, data) fills the <div data-lagpair=uid> with sliders and an SVG figure.
// Every text goes through textContent, never parsed as HTML: "<R_tot>" is shown as written.
// Points and curves carry a <title> child (the browser's tooltip on hover) with their values.
(function () {
  "use strict";
  var VERSION = 3;
  if (window.lagpairStatic && window.lagpairStatic.version >= VERSION) return;
  var NS = "http://www.w3.org/2000/svg";
  var C = {naive: "#d62728", passive: "#1f77b4", best: "#ff7f0e", grey: "#595959", light: "#bfbfbf",
           learned: "#56b4e9", acw: "#b7e4b0", cw: "#fdd0a2", agent1: "#1f77b4", agent2: "#ff7f0e"};

  function el(parent, tag, attrs, text) {
    var e = document.createElementNS(NS, tag);
    for (var k in attrs) e.setAttribute(k, attrs[k]);
    if (text !== undefined) e.textContent = text;
    parent.appendChild(e);
    return e;
  }

  // The hover values of an SVG element: a <title> child, set as text (escaped like every other text).
  function tip(e, text) {
    el(e, "title", {}, text);
    return e;
  }

  function f4(v) { return v.toFixed(4); }

  // The stderr of <R_tot> = <R_lambda> + beta <R_E> from the parts of static.py's _stderr_parts.
  function seAt(parts, i, beta) {
    var a = parts.se_lambda[i], c = parts.se_E[i];
    return Math.sqrt(Math.max(0, a * a + 2 * beta * parts.rho[i] * a * c + beta * beta * c * c));
  }

  // "<R_lambda> = ... +- ..., <R_E> = ... +- ...; <R_tot>(beta = b) = ... +- ..." of point i.
  function values(Rl, RE, parts, i, beta, betaText) {
    return "<R_lambda> = " + f4(Rl) + " +- " + f4(parts.se_lambda[i]) + ", <R_E> = " + f4(RE) + " +- " +
           f4(parts.se_E[i]) + "; <R_tot>(beta = " + betaText + ") = " + f4(Rl + beta * RE) + " +- " +
           f4(seAt(parts, i, beta));
  }

  function niceTicks(lo, hi, n) {
    var raw = (hi - lo) / n, mag = Math.pow(10, Math.floor(Math.log10(raw))), r = raw / mag;
    var step = (r < 1.5 ? 1 : r < 3 ? 2 : r < 7 ? 5 : 10) * mag, out = [];
    for (var v = Math.ceil(lo / step) * step; v <= hi + 1e-9 * (hi - lo); v += step) out.push(v);
    var digits = Math.max(0, -Math.floor(Math.log10(step) + 1e-9));
    return out.map(function (t) { return [t, (Math.abs(t) < step / 2 ? 0 : t).toFixed(digits)]; });
  }

  // A linear axes in the box [x, y, w, h] of the SVG, drawing in data coordinates, clipped to the box.
  function Axes(svg, id, box, xlim, ylim, o) {
    o = o || {};
    this.box = box; this.xlim = xlim; this.ylim = ylim;
    var clip = el(el(svg, "defs", {}), "clipPath", {id: id});
    el(clip, "rect", {x: box[0], y: box[1], width: box[2], height: box[3]});
    el(svg, "rect", {x: box[0], y: box[1], width: box[2], height: box[3], fill: "white", stroke: "black"});
    var self = this;
    if (!o.noTicks) {
      niceTicks(xlim[0], xlim[1], 5).forEach(function (t) {
        var X = self.X(t[0]);
        el(svg, "line", {x1: X, x2: X, y1: box[1] + box[3], y2: box[1] + box[3] + 4, stroke: "black"});
        el(svg, "text", {x: X, y: box[1] + box[3] + 16, "text-anchor": "middle", "font-size": 11}, t[1]);
      });
      niceTicks(ylim[0], ylim[1], 5).forEach(function (t) {
        var Y = self.Y(t[0]);
        el(svg, "line", {x1: box[0] - 4, x2: box[0], y1: Y, y2: Y, stroke: "black"});
        el(svg, "text", {x: box[0] - 6, y: Y + 4, "text-anchor": "end", "font-size": 11}, t[1]);
      });
    }
    if (o.xlabel) el(svg, "text", {x: box[0] + box[2] / 2, y: box[1] + box[3] + 34, "text-anchor": "middle",
                                   "font-size": 12}, o.xlabel);
    if (o.ylabel) el(svg, "text", {x: 0, y: 0, "text-anchor": "middle", "font-size": 12,
                                   transform: "translate(" + (box[0] - 46) + "," + (box[1] + box[3] / 2) +
                                              ") rotate(-90)"}, o.ylabel);
    if (o.title) el(svg, "text", {x: box[0] + box[2] / 2, y: box[1] - 8, "text-anchor": "middle",
                                  "font-size": 11}, o.title);
    this.g = el(svg, "g", {"clip-path": "url(#" + id + ")"});
  }
  Axes.prototype.X = function (v) {
    return this.box[0] + (v - this.xlim[0]) / (this.xlim[1] - this.xlim[0]) * this.box[2];
  };
  Axes.prototype.Y = function (v) {
    return this.box[1] + this.box[3] - (v - this.ylim[0]) / (this.ylim[1] - this.ylim[0]) * this.box[3];
  };
  Axes.prototype.line = function (xs, ys, style) {
    var self = this, pts = xs.map(function (x, i) { return self.X(x).toFixed(1) + "," + self.Y(ys[i]).toFixed(1); });
    return el(this.g, "polyline", Object.assign({points: pts.join(" "), fill: "none"}, style));
  };
  Axes.prototype.band = function (xs, lo, hi, style) {
    var self = this, pts = [];
    xs.forEach(function (x, i) { pts.push(self.X(x).toFixed(1) + "," + self.Y(lo[i]).toFixed(1)); });
    for (var i = xs.length - 1; i >= 0; i--) pts.push(self.X(xs[i]).toFixed(1) + "," + self.Y(hi[i]).toFixed(1));
    return el(this.g, "polygon", Object.assign({points: pts.join(" ")}, style));
  };
  Axes.prototype.marker = function (x, y, shape, size, style) {
    return marker(this.g, this.X(x), this.Y(y), shape, size, style);
  };
  Axes.prototype.text = function (x, y, s, attrs) {
    return el(this.g, "text", Object.assign({x: this.X(x), y: this.Y(y), "font-size": 10}, attrs), s);
  };

  function polygon(n, r, inner) {  // a regular polygon (or a star with inner radius) pointing up
    var pts = [], k = inner ? 2 * n : n;
    for (var i = 0; i < k; i++) {
      var a = -Math.PI / 2 + i * 2 * Math.PI / k, rr = inner && i % 2 ? inner * r : r;
      pts.push((rr * Math.cos(a)).toFixed(2) + "," + (rr * Math.sin(a)).toFixed(2));
    }
    return pts.join(" ");
  }

  function marker(parent, X, Y, shape, size, style) {
    var r = size / 2;
    if (shape === "o") return el(parent, "circle", Object.assign({cx: X, cy: Y, r: r}, style));
    var pts = {"^": polygon(3, r * 1.2), "s": polygon(4, r * 1.3), "p": polygon(5, r * 1.1),
               "*": polygon(5, r * 1.3, 0.45)}[shape];
    return el(parent, "polygon", Object.assign({points: pts, transform: "translate(" + X.toFixed(1) + "," +
                                                Y.toFixed(1) + ")"}, style));
  }

  function legend(svg, x, y, items) {  // items: [label, {line style} or null, marker shape or null, marker style]
    items.forEach(function (it, i) {
      var Y = y + 14 * i;
      if (it[1]) el(svg, "line", Object.assign({x1: x, x2: x + 18, y1: Y, y2: Y}, it[1]));
      if (it[2]) marker(svg, x + 9, Y, it[2], 8, it[3]);
      el(svg, "text", {x: x + 24, y: Y + 4, "font-size": 10}, it[0]);
    });
  }

  function slider(host, name, labels, start, onInput) {
    var wrap = document.createElement("label");
    wrap.style.marginRight = "2em";
    wrap.appendChild(document.createTextNode(name + " "));
    var input = document.createElement("input");
    input.type = "range"; input.min = 0; input.max = labels.length - 1; input.step = 1; input.value = start;
    input.setAttribute("aria-label", name);
    input.className = "lp-slider lp-" + name;
    input.disabled = labels.length < 2;
    input.style.verticalAlign = "middle";
    var out = document.createElement("output");
    out.style.display = "inline-block"; out.style.minWidth = "3em"; out.style.marginLeft = "0.5em";
    out.textContent = labels[start];
    input.addEventListener("input", function () { out.textContent = labels[+input.value]; onInput(+input.value); });
    wrap.appendChild(input); wrap.appendChild(out); host.appendChild(wrap);
    return {input: input, out: out, setLabels: function (l, v) {
      labels = l; input.max = l.length - 1; input.value = v; out.textContent = l[v]; input.disabled = l.length < 2;
    }};
  }

  function fmt(v) { return +v.toPrecision(6) + ""; }

  // ---- chapter 4: the 81 heuristics at (tau, beta) ----------------------------------------------------------
  function drawHeuristics(svg, uid, d, t, b) {
    var f = d.frames[t], beta = d.betas[b], best = f.best[b], mean = f.mean[b];
    var bt = beta.toFixed(2), at = " (tau = " + fmt(f.tau) + "): ";
    var name = function (i) {
      return (i === d.naive ? "naive, " : i === d.passive ? "passive, " : "") + "heuristic " + d.codes[i];
    };
    var hover = function (i) { return name(i) + at + values(f.R_lambda[i], f.R_E[i], f, i, beta, bt); };
    var bestText = "best heuristic at beta = " + bt + ": " + hover(best);
    var slope = (f.law[1][1] - f.law[1][0]) / (f.law[0][1] - f.law[0][0]);
    var pl = new Axes(svg, uid + "-p", [70, 30, 380, 300], f.xlim, f.ylim,
                      {xlabel: "<R_E> (energy; larger = less swimming)",
                       ylabel: "<R_lambda> (separation; larger = slower)", title: f.title});
    tip(pl.line(f.law[0], f.law[1], {stroke: "black", "stroke-dasharray": "5,3"}),
        "tau -> 0 law, Eq. (linearity): <R_lambda> = " + f4(f.law[1][0] - slope * f.law[0][0]) + " + " +
        f4(slope) + " <R_E>");
    tip(pl.line(f.front.map(function (i) { return f.R_E[i]; }), f.front.map(function (i) { return f.R_lambda[i]; }),
                {stroke: "black"}),
        "Pareto front at tau = " + fmt(f.tau) + ": " + f.front.length + " of 81 heuristics, <R_E> from " +
        f4(f.R_E[f.front[0]]) + " to " + f4(f.R_E[f.front[f.front.length - 1]]));
    f.R_E.forEach(function (x, i) { tip(pl.marker(x, f.R_lambda[i], "^", 6, {fill: C.grey}), hover(i)); });
    f.front.forEach(function (i) {
      tip(pl.marker(f.R_E[i], f.R_lambda[i], "o", 11, {fill: "none", stroke: "black"}), "on the front: " + hover(i));
    });
    tip(pl.marker(f.R_E[d.naive], f.R_lambda[d.naive], "s", 9, {fill: C.naive}), hover(d.naive));
    tip(pl.marker(f.R_E[d.passive], f.R_lambda[d.passive], "p", 11, {fill: C.passive}), hover(d.passive));
    f.supported.forEach(function (i) {
      pl.text(f.R_E[i], f.R_lambda[i], d.codes[i], {dx: 6, dy: -8, "font-size": 9});
    });
    tip(pl.line(f.xlim, f.xlim.map(function (x) { return mean - beta * x; }), {stroke: C.best, "stroke-width": 1.5,
                                                                                "class": "lp-iso"}),
        "constant <R_tot> = " + f4(mean) + " +- " + f4(f.stderr[b]) + " at beta = " + bt + " (tau = " + fmt(f.tau) +
        "), through the best heuristic " + d.codes[best]);
    tip(pl.marker(f.R_E[best], f.R_lambda[best], "*", 18, {fill: C.best, stroke: "black", "class": "lp-best"}),
        bestText);
    legend(svg, 80, 250, [["81 heuristics", null, "^", {fill: C.grey}],
                          ["their Pareto front", {stroke: "black"}, "o", {fill: "none", stroke: "black"}],
                          ["naive (" + d.codes[d.naive] + ")", null, "s", {fill: C.naive}],
                          ["passive (" + d.codes[d.passive] + ")", null, "p", {fill: C.passive}],
                          ["tau -> 0 law, Eq. (linearity)", {stroke: "black", "stroke-dasharray": "5,3"}],
                          ["best at this beta: " + d.codes[best], {stroke: C.best}, "*", {fill: C.best,
                                                                                           stroke: "black"}]]);
    var bl = new Axes(svg, uid + "-l", [560, 30, 400, 300], [d.betas[0], d.betas[d.betas.length - 1]], f.lines_ylim,
                      {xlabel: "beta", ylabel: "<R_tot> = <R_lambda> + beta <R_E>",
                       title: "<R_tot> vs beta: one line per heuristic"});
    var ends = [d.betas[0], d.betas[d.betas.length - 1]];
    var lineOf = function (i, style) {
      return tip(bl.line(ends, ends.map(function (x) { return f.R_lambda[i] + x * f.R_E[i]; }), style),
                 name(i) + at + "<R_tot> = " + f4(f.R_lambda[i]) + " + (" + f4(f.R_E[i]) + ") beta; at beta = " + bt +
                 ": " + f4(f.R_lambda[i] + beta * f.R_E[i]) + " +- " + f4(seAt(f, i, beta)));
    };
    f.R_E.forEach(function (_, i) { lineOf(i, {stroke: C.light, "stroke-width": 0.7}); });
    lineOf(d.naive, {stroke: C.naive, "stroke-width": 2});
    lineOf(d.passive, {stroke: C.passive, "stroke-width": 2});
    tip(bl.line(d.betas, f.envelope, {stroke: "black", "stroke-width": 1.5, "stroke-dasharray": "6,3"}),
        "best heuristic at each beta (upper envelope, tau = " + fmt(f.tau) + "); at beta = " + bt + ": " +
        d.codes[best] + ", <R_tot> = " + f4(mean) + " +- " + f4(f.stderr[b]));
    f.labels.forEach(function (l) { bl.text(l[1], l[2], d.codes[l[0]], {dy: -6, "text-anchor": "middle",
                                                                        "font-size": 9}); });
    tip(bl.line([beta, beta], f.lines_ylim, {stroke: C.best, "stroke-width": 1.5, "class": "lp-beta"}),
        "beta = " + bt);
    tip(bl.marker(beta, mean, "*", 14, {fill: C.best, stroke: "black"}), bestText);
    legend(svg, 790, 45, [["naive", {stroke: C.naive, "stroke-width": 2}],
                          ["passive", {stroke: C.passive, "stroke-width": 2}],
                          ["best heuristic (upper envelope)", {stroke: "black", "stroke-dasharray": "6,3"}]]);
    return f.text[b];
  }

  // ---- chapter 7: the best learned policy at (tau, beta) ----------------------------------------------------
  // The table of a set's observation model: each state in its cell [column, row, size] of the paper's 4 x 4
  // (states.table_cells), its hover text the state's label and action; a richer model's paper cells outlined.
  function policyTable(svg, d, p, box) {
    var n = 4, u = box[2] / n;
    p.policy.forEach(function (a, state) {
      var cell = d.cells[state], k = cell[2], s = k * u, x0 = box[0] + cell[0] * u, y0 = box[1] + cell[1] * u;
      var face = p.counter[state] > 0 ? C.acw : p.counter[state] < 0 ? C.cw : "white";
      tip(el(svg, "rect", {x: x0, y: y0, width: s, height: s, fill: face, stroke: "#999", "class": "lp-state"}),
          "state " + state + ": " + d.states[state] + "; action " + a);
      var yc = y0 + s / 2, xs = [x0 + 0.3 * s, x0 + 0.7 * s];
      el(svg, "line", {x1: xs[0], x2: xs[1], y1: yc, y2: yc, stroke: "#888", "stroke-dasharray": "2,2"});
      xs.forEach(function (xa, agent) {
        var dir = d.directions[a][agent], color = agent ? C.agent2 : C.agent1, h = 7 * Math.sqrt(k);
        el(svg, "circle", {cx: xa, cy: yc, r: 3.5 * Math.sqrt(k), fill: color});
        if (dir[0] || dir[1]) {
          var xe = xa + 0.26 * s * dir[0], ye = yc - 0.34 * s * dir[1];
          el(svg, "line", {x1: xa, y1: yc, x2: xe, y2: ye, stroke: color, "stroke-width": 2 * Math.sqrt(k)});
          var ang = Math.atan2(ye - yc, xe - xa);
          el(svg, "polygon", {fill: color, points: [[xe, ye], [xe - h * Math.cos(ang - 0.4), ye - h * Math.sin(ang - 0.4)],
                                                    [xe - h * Math.cos(ang + 0.4), ye - h * Math.sin(ang + 0.4)]]
                                                   .map(function (q) { return q[0].toFixed(1) + "," + q[1].toFixed(1); })
                                                   .join(" ")});
        }
      });
      if (k >= 0.5) el(svg, "text", {x: x0 + 3, y: y0 + 10, "font-size": 8, fill: "#555"}, String(a));
    });
    if (p.policy.length > n * n) {
      for (var i = 0; i < n * n; i++) {
        el(svg, "rect", {x: box[0] + (i % n) * u, y: box[1] + Math.floor(i / n) * u, width: u, height: u,
                         fill: "none", stroke: "#333", "stroke-width": 1.5});
      }
    }
    d.par_levels.forEach(function (name, i) {  // rows: strong contraction on top
      el(svg, "text", {x: box[0] - 4, y: box[1] + (i + 0.5) * u + 3, "text-anchor": "end", "font-size": 9}, name);
    });
    d.perp_levels.forEach(function (name, i) {
      var X = box[0] + (i + 0.5) * u, Y = box[1] + box[3] + 10;
      el(svg, "text", {x: X, y: Y, "text-anchor": "end", "font-size": 9, transform: "rotate(-30," + X + "," + Y + ")"},
         name);
    });
  }

  function extent(values, pad) {
    var lo = Math.min.apply(null, values), hi = Math.max.apply(null, values), m = pad * (hi - lo || 1);
    return [lo - m, hi + m];
  }

  function drawLearning(svg, uid, d, t, b) {
    var f = d.frames[t], p = f.betas[b], pt = p.point, B = f.betas.length, bt = fmt(p.beta);
    var at = " (tau = " + fmt(f.tau) + "): ";
    var bestText = "best learned policy at beta = " + bt + ", run " + p.run + at + "<R_lambda> = " + f4(pt[1]) +
                   " +- " + f4(pt[3]) + ", <R_E> = " + f4(pt[0]) + " +- " + f4(pt[2]) + "; <R_tot> = " +
                   f4(p.R_tot) + " +- " + f4(p.R_tot_stderr);
    el(svg, "text", {x: 550, y: 14, "text-anchor": "middle", "font-size": 11}, f.scale);
    var model = d.sets.length > 1 ? " (" + d.label + ", " + d.cells.length + " states)" : "";
    el(svg, "text", {x: 210, y: 40, "text-anchor": "middle", "font-size": 11},
       "best learned" + model + ", beta = " + fmt(p.beta) + " (run " + p.run + ")");
    policyTable(svg, d, p, [100, 50, 240, 240]);
    var xs = f.heuristics.map(function (q) { return q[0]; }).concat(f.learned.map(function (q) { return q[0]; }));
    var ys = f.heuristics.map(function (q) { return q[1]; }).concat(f.learned.map(function (q) { return q[1]; }));
    var xl = extent(xs, 0.05), yl = extent(ys, 0.05);
    var ax = new Axes(svg, uid + "-f", [450, 50, 280, 260], xl, yl,
                      {xlabel: "<R_E>", ylabel: "<R_lambda>",
                       title: "<R_tot> = " + p.R_tot.toFixed(4) + " +- " + p.R_tot_stderr.toFixed(4)});
    f.heuristics.forEach(function (q, i) {
      tip(ax.marker(q[0], q[1], "^", 5, {fill: "#808080"}),
          "heuristic " + d.codes[i] + at + values(q[1], q[0], f.heuristics_stderr, i, p.beta, bt));
    });
    f.learned.forEach(function (q, i) {  // point i is run floor(i / B) at beta index i % B (Study.test.mean)
      var own = f.betas[i % B].beta;
      tip(ax.marker(q[0], q[1], "o", 6, {fill: "none", stroke: C.learned, "stroke-opacity": 0.6}),
          "learned, run " + Math.floor(i / B) + ", beta = " + fmt(own) + at + "<R_lambda> = " + f4(q[1]) +
          ", <R_E> = " + f4(q[0]) + "; <R_tot>(beta = " + fmt(own) + ") = " + f4(q[1] + own * q[0]) + " +- " +
          f4(f.learned_stderr[i]));
    });
    tip(ax.line(f.front.map(function (q) { return q[0]; }), f.front.map(function (q) { return q[1]; }),
                {stroke: C.passive, "stroke-dasharray": "5,3"}),
        "Pareto front of the learned policies and the heuristics at tau = " + fmt(f.tau) + ": " + f.front.length +
        " points");
    tip(ax.line(xl, xl.map(function (x) { return p.R_tot - p.beta * x; }), {stroke: C.naive, "stroke-dasharray": "2,2"}),
        "constant <R_tot> = " + f4(p.R_tot) + " +- " + f4(p.R_tot_stderr) + " at beta = " + bt + " (tau = " +
        fmt(f.tau) + ")");
    tip(ax.line([pt[0] - pt[2], pt[0] + pt[2]], [pt[1], pt[1]], {stroke: C.naive, "stroke-width": 1.5}), bestText);
    tip(ax.line([pt[0], pt[0]], [pt[1] - pt[3], pt[1] + pt[3]], {stroke: C.naive, "stroke-width": 1.5}), bestText);
    tip(ax.marker(pt[0], pt[1], "o", 11, {fill: C.naive, stroke: "black", "class": "lp-best"}), bestText);
    legend(svg, 460, 250, [["heuristics", null, "^", {fill: "#808080"}],
                           ["learned", null, "o", {fill: "none", stroke: C.learned}],
                           ["best at beta = " + fmt(p.beta), null, "o", {fill: C.naive, stroke: "black"}],
                           ["R_tot = const", {stroke: C.naive, "stroke-dasharray": "2,2"}]]);
    var c = p.curve, lo = c.mean.map(function (m, i) { return m - c.std[i]; });
    var hi = c.mean.map(function (m, i) { return m + c.std[i]; });
    var cx = new Axes(svg, uid + "-c", [810, 50, 270, 260], extent(c.x, 0.02), extent(lo.concat(hi), 0.05),
                      {xlabel: "episode", ylabel: "R_tot",
                       title: "its learning curve (" + f.episodes.toLocaleString("en-US") + " episodes)"});
    var last = c.x.length - 1, of = "run " + p.run + ", beta = " + bt + at;
    tip(cx.band(c.x, lo, hi, {fill: "#d9d9d9"}),
        "single episodes, " + of + "R_tot = " + f4(c.mean[last]) + " +- " + f4(c.std[last]) + " (std) near episode " +
        Math.round(c.x[last]));
    tip(cx.line(c.x, c.mean, {stroke: C.passive, "stroke-width": 2, "class": "lp-curve"}),
        "learning curve, " + of + "running average of R_tot over " + c.window + " episodes, from " + f4(c.mean[0]) +
        " to " + f4(c.mean[last]) + " (episode " + Math.round(c.x[last]) + ")");
    legend(svg, 880, 280, [["single episodes: mean +- std", {stroke: "#d9d9d9", "stroke-width": 6}],
                           ["running average (" + c.window + " episodes)", {stroke: C.passive, "stroke-width": 2}]]);
    return p.text;
  }

  var KINDS = {heuristics: [drawHeuristics, "0 0 1000 390"], learning: [drawLearning, "0 0 1100 370"]};

  function mount(uid, kind, d) {
    var roots = document.querySelectorAll('[data-lagpair="' + uid + '"]'), root = null;
    for (var i = 0; i < roots.length; i++) if (!roots[i].lagpairMounted) { root = roots[i]; break; }
    if (!root) return;
    root.lagpairMounted = true;
    // learning: sets of one observation model each (d.sets; start [set, tau, beta]); heuristics: one set, d itself
    var sets = d.sets || [d], multi = kind === "learning", s = multi ? d.start[0] : 0;
    var t = d.start[multi ? 1 : 0], b = d.start[multi ? 2 : 1];
    var view = function () { return multi ? Object.assign({}, d, sets[s]) : d; };
    var draw = KINDS[kind][0];
    var svg = el(root.querySelector(".lp-figure"), "svg", {viewBox: KINDS[kind][1], width: "100%",
                                                           role: "img", "font-family": "sans-serif"});
    var text = root.querySelector(".lp-text"), controls = root.querySelector(".lp-controls");
    var betaLabels = function () {
      return kind === "heuristics" ? d.betas.map(function (v) { return v.toFixed(2); })
                                   : sets[s].frames[t].betas.map(function (q) { return fmt(q.beta); });
    };
    root.lagpairDraws = 0;
    var redraw = function () {
      while (svg.firstChild) svg.removeChild(svg.firstChild);
      text.textContent = draw(svg, uid, view(), t, b);
      root.lagpairDraws += 1;
    };
    var clampBeta = function () {
      if (kind === "learning") { b = Math.min(b, sets[s].frames[t].betas.length - 1); betaSlider.setLabels(betaLabels(), b); }
    };
    if (sets.length > 1) {
      slider(controls, "observation", sets.map(function (q) { return q.label; }), s, function (v) {
        s = v;
        t = Math.min(t, sets[s].taus.length - 1);
        tauSlider.setLabels(sets[s].taus.map(fmt), t);
        clampBeta();
        redraw();
      });
    }
    var tauSlider = slider(controls, "tau", sets[s].taus.map(fmt), t, function (v) {
      t = v;
      clampBeta();
      redraw();
    });
    var betaSlider = slider(controls, "beta", betaLabels(), b, function (v) { b = v; redraw(); });
    redraw();
  }

  window.lagpairStatic = {version: VERSION, mount: mount};
})();
