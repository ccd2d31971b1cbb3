// graphsim's report page: decodes the embedded run and draws it with uPlot.
//
// The run is embedded as base64 of zlib-compressed float64 columns (t, each output, the
// mode index), each value XORed with the one before it in its column and the bytes
// shuffled (all first bytes, then all second bytes, ...) so that what neighbouring
// samples share compresses. The browser's own DecompressionStream inflates it: nothing is
// fetched and no library but uPlot is needed.
"use strict";

async function graphsimInflate(encoded) {
  const packed = Uint8Array.from(atob(encoded), (c) => c.charCodeAt(0));
  const stream = new Blob([packed]).stream().pipeThrough(new DecompressionStream("deflate"));
  return new Uint8Array(await new Response(stream).arrayBuffer());
}

async function graphsimColumns(encoded, columns, rows) {
  const shuffled = await graphsimInflate(encoded);
  const count = columns * rows;
  const bytes = new Uint8Array(count * 8);
  for (let b = 0; b < 8; b++) {
    const plane = shuffled.subarray(b * count, (b + 1) * count);
    for (let i = 0; i < count; i++) bytes[i * 8 + b] = plane[i];
  }
  // Undo the XOR with the previous value, 64 bits as two 32-bit halves.
  const words = new Uint32Array(bytes.buffer);
  for (let c = 0; c < columns; c++) {
    for (let i = c * rows + 1; i < (c + 1) * rows; i++) {
      words[2 * i] ^= words[2 * i - 2];
      words[2 * i + 1] ^= words[2 * i - 1];
    }
  }
  const values = new Float64Array(bytes.buffer);
  return Array.from({ length: columns }, (_, c) => values.subarray(c * rows, (c + 1) * rows));
}

// Seven significant digits: what the legend shows at the cursor.
function graphsimNumber(v) {
  if (v == null || Number.isNaN(v)) return "—";
  return Number(v.toPrecision(7)).toString();
}

// Axis ticks with the digits that tell them apart.
function graphsimTicks(u, ticks) {
  return ticks.map((v) => Number(v.toPrecision(6)).toString());
}

const GRAPHSIM_COLOURS = ["#1f5fa8", "#b8420f", "#2a8a3e", "#7a3fa0", "#0f8a8a", "#a0306a",
  "#6b6b1f", "#3f4fa0", "#c27c0e", "#555555"];

// Vertical lines at the marks (mode switches, the stop, a coupling point) with their labels.
function graphsimMarks(marks) {
  return {
    hooks: {
      draw: [(u) => {
        const ctx = u.ctx;
        const { top, height } = u.bbox;
        ctx.save();
        ctx.font = `${Math.round(11 * devicePixelRatio)}px sans-serif`;
        for (const e of marks) {
          const x = u.valToPos(e.x, "x", true);
          if (x < u.bbox.left || x > u.bbox.left + u.bbox.width) continue;
          ctx.strokeStyle = e.kind === "stop" ? "#b8420f" : "#7a3fa0";
          ctx.setLineDash([5 * devicePixelRatio, 4 * devicePixelRatio]);
          ctx.beginPath();
          ctx.moveTo(x, top);
          ctx.lineTo(x, top + height);
          ctx.stroke();
          ctx.fillStyle = ctx.strokeStyle;
          ctx.fillText(e.label, x + 3 * devicePixelRatio, top + 12 * devicePixelRatio);
        }
        ctx.restore();
      }],
    },
  };
}

// The wheel zooms the time axis about the cursor; a drag with Shift held pans it.
function graphsimWheelAndPan() {
  return {
    hooks: {
      ready: [(u) => {
        const over = u.over;
        over.addEventListener("wheel", (ev) => {
          ev.preventDefault();
          const { left, width } = over.getBoundingClientRect();
          const at = u.posToVal(ev.clientX - left, "x");
          const factor = ev.deltaY < 0 ? 0.8 : 1.25;
          const { min, max } = u.scales.x;
          u.setScale("x", { min: at - (at - min) * factor, max: at + (max - at) * factor });
        }, { passive: false });
        over.addEventListener("mousedown", (ev) => {
          if (!ev.shiftKey) return;
          ev.stopImmediatePropagation();
          const start = ev.clientX;
          const { min, max } = u.scales.x;
          const perPixel = (max - min) / over.getBoundingClientRect().width;
          const move = (m) => {
            const shift = (start - m.clientX) * perPixel;
            u.setScale("x", { min: min + shift, max: max + shift });
          };
          const up = () => {
            document.removeEventListener("mousemove", move);
            document.removeEventListener("mouseup", up);
          };
          document.addEventListener("mousemove", move);
          document.addEventListener("mouseup", up);
        }, true);
      }],
    },
  };
}

function graphsimPlot(meta, columns, holder, leftUnit, rightUnit) {
  const shown = new Set(meta.shown);
  const series = [{ label: meta.x_label, value: (u, v) => graphsimNumber(v) }];
  meta.names.forEach((name, i) => {
    const unit = meta.units[i];
    series.push({
      label: unit ? `${name} [${unit}]` : name,
      scale: `unit:${unit}`,
      stroke: GRAPHSIM_COLOURS[i % GRAPHSIM_COLOURS.length],
      width: 1.5,
      show: shown.has(name),
      value: (u, v) => graphsimNumber(v),
    });
  });
  const scales = { x: { time: false } };
  for (const unit of new Set(meta.units)) scales[`unit:${unit}`] = { auto: true };
  const axes = [
    { label: meta.x_label, values: graphsimTicks },
    { scale: `unit:${leftUnit}`, label: leftUnit || "(no unit)", size: 70, values: graphsimTicks },
  ];
  if (rightUnit !== null && rightUnit !== leftUnit) {
    axes.push({ scale: `unit:${rightUnit}`, label: rightUnit || "(no unit)", side: 1, size: 70,
      grid: { show: false }, values: graphsimTicks });
  }
  const options = {
    width: Math.max(480, holder.clientWidth - 10),
    height: 420,
    series,
    scales,
    axes,
    cursor: { drag: { x: true, y: false } },
    plugins: [graphsimMarks(meta.marks), graphsimWheelAndPan()],
  };
  const data = [columns[0], ...columns.slice(1, 1 + meta.names.length)];
  return new uPlot(options, data, holder);
}

// One plot section: `id-meta` and `id-data` hold it, `id-plot` shows it.
async function graphsimPlotSection(id) {
  const meta = JSON.parse(document.getElementById(`${id}-meta`).textContent);
  const encoded = document.getElementById(`${id}-data`).textContent.trim();
  const columns = await graphsimColumns(encoded, meta.columns, meta.rows);
  const holder = document.getElementById(`${id}-plot`);
  const left = document.getElementById(`${id}-left`);
  const right = document.getElementById(`${id}-right`);
  for (const select of [left, right]) {
    for (const unit of new Set(meta.units)) {
      const option = document.createElement("option");
      option.value = unit;
      option.textContent = unit || "(no unit)";
      select.appendChild(option);
    }
  }
  left.value = meta.left_unit;
  right.value = meta.right_unit;
  const state = { meta, columns, plot: null };
  const draw = () => {
    if (state.plot) {
      meta.shown = meta.names.filter((_, i) => state.plot.series[i + 1].show);
      state.plot.destroy();
    }
    state.plot = graphsimPlot(meta, columns, holder, left.value, right.value);
  };
  left.addEventListener("change", draw);
  right.addEventListener("change", draw);
  document.getElementById(`${id}-reset`).addEventListener("click", () => {
    state.plot.setScale("x", { min: columns[0][0], max: columns[0][meta.rows - 1] });
  });
  draw();
  return state;
}

// CSV as graphsim writes it: commas, fields with commas quoted, no quotes inside.
function graphsimCsv(text) {
  return text.trim().split("\n").map((line) => {
    const fields = [];
    let field = "", quoted = false;
    for (const c of line) {
      if (c === '"') quoted = !quoted;
      else if (c === "," && !quoted) { fields.push(field); field = ""; }
      else field += c;
    }
    fields.push(field);
    return fields;
  });
}

function graphsimEscape(text) {
  return text.replace(/&/g, "&amp;").replace(/</g, "&lt;").replace(/>/g, "&gt;");
}

// The most table rows drawn at once: the scatter shows every run.
const GRAPHSIM_TABLE_ROWS = 500;

async function graphsimSweep() {
  const node = document.getElementById("sweep-data");
  const text = new TextDecoder().decode(await graphsimInflate(node.textContent.trim()));
  const [header, ...rows] = graphsimCsv(text);
  const numeric = header.map((_, c) => rows.every((r) => r[c] !== "" && !Number.isNaN(Number(r[c]))));
  const state = { header, rows, numeric, order: rows.map((_, k) => k), sortedBy: null, plot: null };
  const table = document.getElementById("sweep-table");
  const drawTable = () => {
    const shown = state.order.slice(0, GRAPHSIM_TABLE_ROWS);
    const head = header.map((h, c) => `<th data-column="${c}">${graphsimEscape(h)}${state.sortedBy === c ? (state.descending ? " ▼" : " ▲") : ""}</th>`).join("");
    const body = shown.map((k) => `<tr>${rows[k].map((v) => `<td>${graphsimEscape(v)}</td>`).join("")}</tr>`).join("");
    const more = rows.length > shown.length ? `<caption>the first ${shown.length} of ${rows.length} runs in this order</caption>` : "";
    table.innerHTML = `<table class="sweep">${more}<tr>${head}</tr>${body}</table>`;
    for (const th of table.querySelectorAll("th")) {
      th.addEventListener("click", () => {
        const c = Number(th.dataset.column);
        state.descending = state.sortedBy === c ? !state.descending : false;
        state.sortedBy = c;
        const key = (k) => (numeric[c] ? Number(rows[k][c]) : rows[k][c]);
        state.order.sort((a, b) => (key(a) < key(b) ? -1 : key(a) > key(b) ? 1 : 0) * (state.descending ? -1 : 1));
        drawTable();
      });
    }
  };
  const xs = document.getElementById("sweep-x"), ys = document.getElementById("sweep-y");
  header.forEach((h, c) => {
    if (!numeric[c]) return;
    for (const select of [xs, ys]) {
      const option = document.createElement("option");
      option.value = c;
      option.textContent = h;
      select.appendChild(option);
    }
  });
  const choices = header.map((_, c) => c).filter((c) => numeric[c] && header[c] !== "run");
  xs.value = choices[0] ?? 0;
  ys.value = choices[choices.length - 1] ?? 0;
  const drawScatter = () => {
    const [cx, cy] = [Number(xs.value), Number(ys.value)];
    const pairs = rows.map((r) => [Number(r[cx]), Number(r[cy])]).sort((a, b) => a[0] - b[0] || a[1] - b[1]);
    // uPlot reads x as increasing: runs that share an x (other parameters varied) are
    // moved apart by a part in 1e12, far below what the axis or legend shows.
    for (let k = 1; k < pairs.length; k++) {
      if (pairs[k][0] <= pairs[k - 1][0]) {
        pairs[k][0] = pairs[k - 1][0] + Math.max(Math.abs(pairs[k - 1][0]) * 1e-12, 1e-300);
      }
    }
    if (state.plot) state.plot.destroy();
    state.plot = new uPlot({
      width: Math.max(480, table.clientWidth - 10), height: 380,
      scales: { x: { time: false } },
      series: [{ label: header[cx], value: (u, v) => graphsimNumber(v) },
        { label: header[cy], stroke: GRAPHSIM_COLOURS[0], paths: () => null,
          points: { show: true, size: 6, fill: GRAPHSIM_COLOURS[0] }, value: (u, v) => graphsimNumber(v) }],
      axes: [{ label: header[cx], values: graphsimTicks }, { label: header[cy], size: 70, values: graphsimTicks }],
    }, [pairs.map((p) => p[0]), pairs.map((p) => p[1])], document.getElementById("sweep-plot"));
  };
  xs.addEventListener("change", drawScatter);
  ys.addEventListener("change", drawScatter);
  drawTable();
  drawScatter();
  return state;
}

async function graphsimReport() {
  if (document.getElementById("sweep-data")) window.graphsimSweepState = await graphsimSweep();
  window.graphsimPlots = {};
  for (const section of document.querySelectorAll("section[data-plot]")) {
    const id = section.dataset.plot;
    window.graphsimPlots[id] = await graphsimPlotSection(id);
  }
  const first = Object.values(window.graphsimPlots)[0];
  if (first) window.graphsimReport = first;
  document.body.dataset.ready = "true";
}

graphsimReport().catch((e) => {
  console.error(e);
  document.body.dataset.ready = "failed";
});
