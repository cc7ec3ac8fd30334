// Shared by the live pages of `run --live` and `server --live` (inlined by hub.rs).
function fmt(r) { return r === null || r === undefined ? null : r.toFixed(8); }

function table(el, head, rows) {
  el.innerHTML = "<tr>" + head.map(h => "<th>" + h + "</th>").join("") + "</tr>" +
    rows.map(r => "<tr>" + r.map(c => "<td>" + c + "</td>").join("") + "</tr>").join("");
}

// The delay keys of a count map in order: "none" first, then by age in ticks.
function ages(maps) {
  const keys = new Set();
  for (const m of maps) for (const k of Object.keys(m)) keys.add(k);
  return [...keys].sort((a, b) => (a === "none" ? -1 : b === "none" ? 1 : a - b));
}

// Subscribes to /events: counts the frames into #updates, shows the stream's state
// in #status, hands every frame to render(u), closes after the frame with done.
function stream(render, overText) {
  let frames = 0;
  const es = new EventSource("/events");
  es.onopen = () => { document.getElementById("status").textContent = "live"; };
  es.onmessage = (m) => {
    const u = JSON.parse(m.data);
    frames += 1;
    document.getElementById("updates").textContent = frames;
    render(u);
    if (u.done) { document.getElementById("status").textContent = overText; es.close(); }
  };
  es.onerror = () => { document.getElementById("status").textContent = "disconnected"; };
}
