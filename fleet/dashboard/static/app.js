// The dashboard page: one WebSocket brings the fleet's sections (only those that changed, at most the
// server's push rate); the fleet view, the robot view and the BT studio draw from them. Nothing typed or
// clicked here is sent to the fleet: the socket is read-only for the page.

import { FleetView } from "./fleet.js";
import { RobotView } from "./robot.js";
import { Studio } from "./studio.js";
import { simulateDocument } from "./btsim.js";

const store = { frames: 0, connected: false };
let selectedRobot = null;

const robotView = new RobotView(store, {
  openInStudio: (xml, name) => { showTab("studio"); studio.openXml(xml, name); },
  onShow: () => { if (store.tab === "robot") setRoute(); },
});
const fleet = new FleetView(store, { onSelectRobot: id => selectRobot(id) });
const studio = new Studio({ store, selectedRobot: () => selectedRobot || robotView.robot });

function selectRobot(id) {
  selectedRobot = id;
  fleet.select(id);
  robotView.show(id);
}

// Each tab has a URL of its own, to link or bookmark: #/fleet, #/robot/<id>, #/studio.
const TABS = ["fleet", "robot", "studio"];
function route() {
  const [tab, ...rest] = location.hash.replace(/^#\/?/, "").split("/");
  return { tab: TABS.includes(tab) ? tab : "fleet", robot: rest.length ? decodeURIComponent(rest.join("/")) : null };
}
function setRoute() {
  const robot = robotView.robot || selectedRobot;
  const hash = store.tab === "robot" && robot ? `#/robot/${encodeURIComponent(robot)}` : `#/${store.tab}`;
  if (location.hash === hash) return;
  // a new tab is a step back can undo; another robot on the robot tab replaces the entry
  if (route().tab !== store.tab) history.pushState(null, "", hash);
  else history.replaceState(null, "", hash);
}
function followRoute() {
  const { tab, robot } = route();
  if (robot && tab === "robot") selectRobot(robot);
  showTab(tab);
}

function showTab(name) {
  for (const b of document.querySelectorAll(".tab")) b.classList.toggle("active", b.dataset.tab === name);
  for (const p of document.querySelectorAll(".tab-page")) p.classList.toggle("active", p.id === `tab-${name}`);
  store.tab = name;
  if (name === "studio") studio.el.focus();
  if (name === "robot") robotView.drawTree();
  if (name === "fleet") fleet.placeLabels();  // measured now that the map is shown
  setRoute();
}
for (const b of document.querySelectorAll(".tab")) b.addEventListener("click", () => showTab(b.dataset.tab));
window.addEventListener("hashchange", followRoute);

document.addEventListener("keydown", e => {
  if (e.altKey && ["1", "2", "3"].includes(e.key)) { e.preventDefault(); showTab(["fleet", "robot", "studio"][Number(e.key) - 1]); return; }
  if (store.tab === "studio") studio.onKey(e);
  else if (e.key === "l" && !["INPUT", "SELECT"].includes(document.activeElement?.tagName)) fleet.setLive(true);
});

// What the page is waiting for, in words, until the fleet is on the map (never a blank page).
function showStatus() {
  const note = document.getElementById("status-note");
  const text = !store.connected
    ? (store.frames ? "Connection to the dashboard server lost: reconnecting…" : "Connecting to the dashboard server…")
    : !store.frames ? "Connected: waiting for the fleet's first update…"
    : !store.map && !store.clock ? "Connected: no world heard in this fleet yet (is `btfleet world` running?)"
    : !store.map ? "Waiting for the world's map…" : "";
  note.textContent = text;
  note.hidden = !text;
  document.getElementById("conn-text").textContent = store.connected ? "" : store.frames ? "reconnecting…" : "connecting…";
}

function onUpdate(sections) {
  const changed = new Set(Object.keys(sections));
  Object.assign(store, sections);
  store.frames++;
  showStatus();
  if (changed.has("clock") && store.clock) {
    const c = store.clock;
    document.getElementById("clock").textContent = `t = ${c.t.toFixed(1)} s · step ${c.step} · ×${c.speed} ${c.mode}${c.running ? "" : " (paused)"}`;
  }
  if (changed.has("meta")) document.getElementById("fleet-name").textContent = `fleet ${store.meta.fleet}`;
  fleet.update(changed);
  robotView.update(changed);
}

function connect() {
  const proto = location.protocol === "https:" ? "wss" : "ws";
  const ws = new WebSocket(`${proto}://${location.host}/ws`);
  const dot = document.getElementById("conn");
  ws.onopen = () => { store.connected = true; dot.className = "conn on"; dot.title = "live connection"; showStatus(); };
  ws.onmessage = evt => {
    const msg = JSON.parse(evt.data);
    if (msg.type === "update") onUpdate(msg.sections);
  };
  ws.onclose = () => {
    store.connected = false;
    dot.className = store.frames ? "conn off" : "conn connecting";
    dot.title = "not connected: trying again every second";
    showStatus();
    setTimeout(connect, 1000);
  };
}

followRoute();
showStatus();
connect();
// For tests and the browser console.
window.btfleet = { store, fleet, robotView, studio, simulateDocument, showTab, selectRobot, route };
