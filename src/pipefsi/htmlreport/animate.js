// pipefsi HTML report: animation of the mode shapes (Plotly draws; this only
// moves the traces of the mode figure through one period).
//
// The data (script#pipefsi-mode-data) holds, per mode, complex amplitudes split
// into real and imaginary parts; at phase w t the drawn value is
// Re[v exp(j w t)] = re cos(w t) - im sin(w t), the same as pipefsi.drawing.at_phase.
// Traces of the figure, by index: 0 undeformed, 1 deformed centreline,
// 2 axial diagram, 3 its stems, 4 twist diagram, 5 its stems, 6 nodes.
(function () {
  "use strict";
  function init() {
    var data = JSON.parse(document.getElementById("pipefsi-mode-data").textContent);
    var gd = document.getElementById(data.div);
    var sel = document.getElementById("mode-select");
    var btn = document.getElementById("play");
    var amp = document.getElementById("amplitude");
    var ampOut = document.getElementById("amplitude-value");
    var phaseOut = document.getElementById("phase-value");
    var phaseIn = document.getElementById("phase");
    var geo = data.geometry;
    var steps = data.steps;
    var state = { mode: 0, step: 0, playing: true, amplitude: 1.0, frames: 0, busy: false };
    window.pipefsiReport = state;

    function frame(m, phase, a) {
      var c = Math.cos(phase), s = Math.sin(phase);
      var P = geo.position, N = geo.normal;
      var out = [[[], [], []], [[], [], []], [[], [], []], [[], [], []], [[], [], []]];
      var color = [];
      var ku = a * m.scale, kt = a * m.twist_scale;
      function push(t, x, y, z) { out[t][0].push(x); out[t][1].push(y); out[t][2].push(z); }
      geo.segments.forEach(function (seg, j) {
        if (j > 0) { push(0, null, null, null); push(1, null, null, null);
                     push(3, null, null, null); color.push(0); }
        seg.forEach(function (i) {
          var b = 3 * i;
          var x = P[b], y = P[b + 1], z = P[b + 2];
          var ux = m.u_re[b] * c - m.u_im[b] * s;
          var uy = m.u_re[b + 1] * c - m.u_im[b + 1] * s;
          var uz = m.u_re[b + 2] * c - m.u_im[b + 2] * s;
          push(0, x + ku * ux, y + ku * uy, z + ku * uz);
          color.push(m.p_re[i] * c - m.p_im[i] * s);
          var da = ku * (m.ax_re[i] * c - m.ax_im[i] * s);
          var ax = x + da * N[b], ay = y + da * N[b + 1], az = z + da * N[b + 2];
          push(1, ax, ay, az);
          push(2, x, y, z); push(2, ax, ay, az); push(2, null, null, null);
          var dt = kt * (m.tw_re[i] * c - m.tw_im[i] * s);
          var tx = x + dt * N[b], ty = y + dt * N[b + 1], tz = z + dt * N[b + 2];
          push(3, tx, ty, tz);
          push(4, x, y, z); push(4, tx, ty, tz); push(4, null, null, null);
        });
      });
      return { xyz: out, color: color };
    }

    function draw() {
      var m = data.modes[state.mode];
      var f = frame(m, 2 * Math.PI * state.step / steps, state.amplitude);
      var upd = { x: [], y: [], z: [] };
      for (var t = 0; t < 5; t++) {
        upd.x.push(f.xyz[t][0]); upd.y.push(f.xyz[t][1]); upd.z.push(f.xyz[t][2]);
      }
      upd["line.color"] = [m.has_pressure ? f.color : data.plain_color].concat(data.diagram_colors);
      upd["marker.color"] = [m.has_pressure ? f.color : data.plain_color].concat(data.diagram_colors);
      phaseOut.textContent = (state.step / steps).toFixed(2);
      phaseIn.value = state.step;
      state.busy = true;
      return Plotly.restyle(gd, upd, [1, 2, 3, 4, 5]).then(function () {
        state.frames += 1;
        state.busy = false;
      });
    }

    function selectMode(k) {
      state.mode = k;
      var m = data.modes[k];
      var p = m.has_pressure ? m.pmax : 1.0;
      return Plotly.restyle(gd, {
        visible: [m.shows_axial, m.shows_axial, m.shows_twist, m.shows_twist]
      }, [2, 3, 4, 5]).then(function () {
        return Plotly.restyle(gd, {
          "line.cmin": -p, "line.cmax": p, "marker.cmin": -p, "marker.cmax": p,
          "line.showscale": m.has_pressure
        }, [1]);
      }).then(function () {
        return Plotly.relayout(gd, { "title.text": m.label });
      }).then(draw);
    }

    sel.addEventListener("change", function () { selectMode(parseInt(sel.value, 10)); });
    btn.addEventListener("click", function () {
      state.playing = !state.playing;
      if (state.playing) {   // go on from the instant shown
        t0 = performance.now() - (state.step / steps) * data.period_ms;
      }
      btn.textContent = state.playing ? "pause" : "play";
    });
    // the phase slider: stops the motion and shows the chosen instant
    phaseIn.addEventListener("input", function () {
      if (state.playing) { btn.click(); }
      state.step = parseInt(phaseIn.value, 10) % steps;
      draw();
    });
    amp.addEventListener("input", function () {
      state.amplitude = parseFloat(amp.value);
      ampOut.textContent = state.amplitude.toFixed(2);
      if (!state.playing) { draw(); }
    });

    // time-based: one period lasts data.period_ms whatever the drawing speed
    // (a slow software renderer shows fewer frames, not a slower motion)
    var t0 = performance.now();
    function loop() {
      if (state.playing && !state.busy) {
        var frac = ((performance.now() - t0) / data.period_ms) % 1;
        state.step = Math.floor(frac * steps) % steps;
        draw().then(function () { setTimeout(loop, data.interval_ms); });
      } else {
        setTimeout(loop, data.interval_ms);
      }
    }
    selectMode(0).then(function () { setTimeout(loop, data.interval_ms); });
  }
  if (document.readyState === "complete") { init(); } else { window.addEventListener("load", init); }
})();
