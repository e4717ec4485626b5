// The control panel of one avatar: a slider per ARKit blendshape grouped by face region, the
// live/manual switch, reset and presets, camera controls, recording, and replaying a recording
// CSV onto the avatar from this browser.
import {
  BLENDSHAPE_NAMES,
  NUM_BLENDSHAPES,
  PRESETS,
  REGIONS,
  humanName,
  neutralWeights,
  presetWeights,
  regionOf,
} from '../arkit/blendshapes';
import { frameAt, parseRecordingCsv, type Recording } from '../arkit/recording';
import { h } from './dom';
import { LIMITS, rotate, zoom, type Orbit } from './orbit';

export interface ControlTarget {
  setBlendshapes(weights: Record<string, number>, override: boolean, headRotation?: number[]): void;
  setCamera(o: Orbit): void;
  startRecording(): void;
  stopRecording(): void;
  // Server-side replay of a recording in the server's recording directory onto this avatar.
  startServerReplay(recording: string, loop: boolean): void;
  stopServerReplay(): void;
}

export class ControlPanel {
  readonly el: HTMLElement;
  private weights = neutralWeights();
  private manual = false;
  private recording = false;
  private sliders: HTMLInputElement[] = [];
  private outputs: HTMLOutputElement[] = [];
  private readonly manualSwitch: HTMLInputElement;
  private readonly heldNote: HTMLElement;
  private readonly expression: HTMLElement;
  private readonly recordButton: HTMLButtonElement;
  private readonly recordStatus: HTMLElement;
  private readonly replayStatus: HTMLElement;
  private readonly playButton: HTMLButtonElement;
  private readonly loopBox: HTMLInputElement;
  private readonly cameraReadout: HTMLElement;
  private readonly serverRecordings: HTMLDataListElement;
  private readonly serverRecording: HTMLInputElement;
  private pending = false;
  private replay: { rec: Recording; start: number; last: number; timer: number } | null = null;
  private loaded: Recording | null = null;
  orbit: Orbit = { yawDeg: 0, pitchDeg: 0, distance: 0 };

  constructor(readonly avatarId: string, private readonly target: ControlTarget) {
    this.manualSwitch = h('input', { type: 'checkbox', role: 'switch', id: 'manual-switch' });
    this.manualSwitch.addEventListener('change', () => this.setManual(this.manualSwitch.checked));

    const groups = REGIONS.map((region, gi) => {
      const rows = BLENDSHAPE_NAMES.map((name, i) => ({ name, i })).filter(({ name }) => regionOf(name) === region.id)
        .map(({ name, i }) => {
          const id = `bs-${name}`;
          const slider = h('input', { type: 'range', id, name, min: 0, max: 1, step: 0.01, value: 0,
            'data-index': i });
          // <output> is a live region by default: 52 of them announcing at once on a preset or
          // reset flood a screen reader. The slider itself reports its value.
          const out = h('output', { for: id, id: `${id}-value`, 'aria-live': 'off', 'aria-hidden': 'true' }, '0.00');
          slider.addEventListener('input', () => {
            this.weights[i] = Number(slider.value);
            out.textContent = this.weights[i].toFixed(2);
            if (!this.manual) this.setManual(true);
            this.queueSend();
          });
          this.sliders[i] = slider;
          this.outputs[i] = out;
          return h('div', { class: 'slider-row' }, h('label', { for: id }, humanName(name)), slider, out);
        });
      return h('details', { class: 'region', open: gi < 2 || region.id === 'jaw' || region.id === 'mouth' },
        h('summary', {}, `${region.label} (${rows.length})`),
        h('div', { class: 'sliders', role: 'group', 'aria-label': `${region.label} blendshapes` }, ...rows));
    });

    const presetButtons = Object.keys(PRESETS).map((p) =>
      h('button', { type: 'button', 'data-preset': p, onclick: () => this.applyWeights(presetWeights(p)) }, p[0].toUpperCase() + p.slice(1)));

    this.recordButton = h('button', { type: 'button', id: 'record-button', 'aria-pressed': 'false',
      onclick: () => (this.recording ? target.stopRecording() : target.startRecording()) }, 'Start recording');
    this.recordStatus = h('p', { class: 'status', id: 'record-status', role: 'status' }, 'Not recording.');

    const file = h('input', { type: 'file', id: 'replay-file', accept: '.csv,.txt,text/csv' });
    this.replayStatus = h('p', { class: 'status', id: 'replay-status', role: 'status' }, 'No recording loaded.');
    this.playButton = h('button', { type: 'button', id: 'replay-button', disabled: true,
      onclick: () => (this.replay ? this.stopReplay() : this.startReplay()) }, 'Replay onto this avatar');
    this.loopBox = h('input', { type: 'checkbox', id: 'replay-loop' });
    file.addEventListener('change', async () => {
      const f = file.files?.[0];
      if (!f) return;
      try {
        this.loadRecording(await f.text(), f.name);
      } catch (e) {
        this.loaded = null;
        this.playButton.disabled = true;
        this.replayStatus.textContent = `${f.name}: ${e instanceof Error ? e.message : String(e)}`;
      }
    });

    this.serverRecordings = h('datalist', { id: 'server-recordings' });
    this.serverRecording = h('input', { id: 'server-recording', list: 'server-recordings', autocomplete: 'off',
      placeholder: 'demo-20261213-171500.csv' });
    const serverLoop = h('input', { type: 'checkbox', id: 'server-replay-loop' });
    const serverStatus = h('p', { class: 'status', id: 'server-replay-status', role: 'status' });
    const serverPlay = h('button', { type: 'button', id: 'server-replay-button', onclick: () => {
      const name = this.serverRecording.value.trim();
      if (!name) {
        serverStatus.textContent = 'Name a recording first (one made here appears in the list).';
        return;
      }
      target.startServerReplay(name, serverLoop.checked);
      serverStatus.textContent = `Asked the server to replay ${name}.`;
    } }, 'Replay on the server');
    const serverStop = h('button', { type: 'button', id: 'server-replay-stop', onclick: () => {
      target.stopServerReplay();
      serverStatus.textContent = 'Server replay stopped.';
    } }, 'Stop');

    this.cameraReadout = h('p', { class: 'status', id: 'camera-readout', 'aria-live': 'polite' });
    const camButton = (label: string, fn: () => Orbit) =>
      h('button', { type: 'button', onclick: () => this.setOrbit(fn()) }, label);

    this.heldNote = h('p', { class: 'status', id: 'manual-holder', role: 'status' });
    this.expression = h('section', { class: 'panel-section' },
        h('h2', {}, 'Expression'),
        this.heldNote,
        h('div', { class: 'switch-row' },
          this.manualSwitch,
          h('label', { for: 'manual-switch' }, 'Manual (sliders drive the avatar instead of live mocap)')),
        h('div', { class: 'button-row', role: 'group', 'aria-label': 'Presets' },
          h('button', { type: 'button', id: 'reset-button', onclick: () => this.applyWeights(neutralWeights()) },
            'Reset'),
          ...presetButtons),
        ...groups);
    this.el = h('aside', { class: 'control-panel', 'aria-label': 'Avatar controls' },
      this.expression,
      h('section', { class: 'panel-section' },
        h('h2', {}, 'Camera'),
        h('p', { class: 'hint' }, 'Drag the picture to orbit, scroll or pinch to zoom; with the picture ' +
          'focused, arrow keys orbit and + / − zoom.'),
        h('div', { class: 'button-row', role: 'group', 'aria-label': 'Camera' },
          camButton('◀ Left', () => rotate(this.orbit, 15, 0)),
          camButton('Right ▶', () => rotate(this.orbit, -15, 0)),
          camButton('▲ Up', () => rotate(this.orbit, 0, 10)),
          camButton('▼ Down', () => rotate(this.orbit, 0, -10)),
          camButton('Zoom in', () => zoom(this.orbit, 1 / 1.15)),
          camButton('Zoom out', () => zoom(this.orbit, 1.15)),
          camButton('Reset camera', () => ({ yawDeg: 0, pitchDeg: 0, distance: 0 }))),
        this.cameraReadout),
      h('section', { class: 'panel-section' },
        h('h2', {}, 'Recording'),
        h('div', { class: 'button-row' }, this.recordButton),
        this.recordStatus,
        h('label', { for: 'server-recording' }, 'Replay a server recording onto this avatar'),
        this.serverRecording, this.serverRecordings,
        h('div', { class: 'switch-row' }, serverLoop, h('label', { for: 'server-replay-loop' }, 'Loop')),
        h('div', { class: 'button-row' }, serverPlay, serverStop),
        serverStatus,
        h('label', { for: 'replay-file' }, 'Or replay a file from this computer (splatcast or Live Link Face CSV)'),
        file,
        h('div', { class: 'switch-row' }, this.loopBox, h('label', { for: 'replay-loop' }, 'Loop')),
        h('div', { class: 'button-row' }, this.playButton),
        this.replayStatus),
    );
    this.showOrbit();
  }

  get isManual(): boolean {
    return this.manual;
  }

  // Reflects the server's view of the avatar (another viewer may have changed it). `heldBy` names
  // another participant whose manual control holds the avatar: the sliders wait until they let go.
  update(info: { manualOverride: boolean; recording: boolean; camera?: Partial<Orbit>; heldBy?: string | null }): void {
    const held = info.heldBy ?? null;
    this.heldNote.textContent = held ? `${held} is controlling this avatar by hand; the sliders ` +
      'come back when they let go or leave.' : '';
    for (const input of this.expression.querySelectorAll('input, button')) {
      (input as HTMLInputElement | HTMLButtonElement).disabled = held !== null;
    }
    if (!held && !this.replay && info.manualOverride !== this.manual) {
      this.manual = info.manualOverride;
      this.manualSwitch.checked = this.manual;
    }
    if (info.recording !== this.recording) this.setRecording(info.recording);
    if (info.camera) {
      this.orbit = { yawDeg: info.camera.yawDeg ?? 0, pitchDeg: info.camera.pitchDeg ?? 0,
        distance: info.camera.distance ?? 0 };
      this.showOrbit();
    }
  }

  setRecording(active: boolean, detail = ''): void {
    this.recording = active;
    this.recordButton.textContent = active ? 'Stop recording' : 'Start recording';
    this.recordButton.setAttribute('aria-pressed', String(active));
    this.recordStatus.textContent = active ? `Recording${detail ? ': ' + detail : ''}.`
      : detail ? `Stopped: ${detail}.` : 'Not recording.';
  }

  // Recordings the server reported (RecordingStatus.path), offered for server-side replay.
  setServerRecordings(names: string[]): void {
    this.serverRecordings.replaceChildren(...names.map((n) => h('option', { value: n })));
    if (!this.serverRecording.value && names.length) this.serverRecording.value = names[names.length - 1];
  }

  setOrbit(o: Orbit): void {
    this.orbit = o;
    this.showOrbit();
    this.target.setCamera(o);
  }

  setManual(on: boolean): void {
    this.manual = on;
    this.manualSwitch.checked = on;
    this.send();
  }

  applyWeights(w: Float32Array): void {
    this.weights = Float32Array.from(w);
    for (let i = 0; i < NUM_BLENDSHAPES; i++) {
      this.sliders[i].value = String(this.weights[i]);
      this.outputs[i].textContent = this.weights[i].toFixed(2);
    }
    if (!this.manual) this.setManual(true);
    else this.send();
  }

  loadRecording(text: string, label: string): void {
    this.stopReplay();
    const rec = parseRecordingCsv(text);
    this.loaded = rec;
    this.playButton.disabled = false;
    this.replayStatus.textContent =
      `${label}: ${rec.frames.length} frames, ${rec.durationS.toFixed(1)} s, ${rec.matchedBlendshapes} blendshapes.`;
  }

  startReplay(): void {
    const rec = this.loaded;
    if (!rec) return;
    this.stopReplay();
    const state = { rec, start: performance.now(), last: -1, timer: 0 };
    const tick = () => {
      const elapsed = (performance.now() - state.start) / 1000;
      if (elapsed > rec.durationS) {
        if (this.loopBox.checked) {
          state.start = performance.now();
          state.last = -1;
        } else {
          this.stopReplay();
          return;
        }
      }
      const i = frameAt(rec, elapsed);
      if (i !== state.last) {
        state.last = i;
        const f = rec.frames[i];
        this.target.setBlendshapes(this.named(f.weights), true, f.headRotation ?? undefined);
        this.replayStatus.textContent = `Replaying frame ${i + 1} of ${rec.frames.length}.`;
      }
    };
    state.timer = window.setInterval(tick, 1000 / 60);
    this.replay = state;
    this.playButton.textContent = 'Stop replay';
    tick();
  }

  stopReplay(): void {
    if (!this.replay) return;
    window.clearInterval(this.replay.timer);
    this.replay = null;
    this.playButton.textContent = 'Replay onto this avatar';
    this.replayStatus.textContent = 'Replay stopped.';
    this.send(); // back to the sliders (manual) or to live mocap
  }

  dispose(): void {
    this.stopReplay();
  }

  private showOrbit(): void {
    const o = this.orbit;
    this.cameraReadout.textContent = `yaw ${o.yawDeg.toFixed(0)}°, pitch ${o.pitchDeg.toFixed(0)}°, ` +
      `distance ${o.distance > 0 ? o.distance.toFixed(2) + ' m' : 'default'} ` +
      `(limits ±${LIMITS.pitch}° pitch, ${LIMITS.minDistance}–${LIMITS.maxDistance} m)`;
  }

  private named(w: Float32Array): Record<string, number> {
    const out: Record<string, number> = {};
    for (let i = 0; i < NUM_BLENDSHAPES; i++) out[BLENDSHAPE_NAMES[i]] = w[i];
    return out;
  }

  // Slider drags fire faster than frames render: send at most once per animation frame.
  private queueSend(): void {
    if (this.pending) return;
    this.pending = true;
    requestAnimationFrame(() => {
      this.pending = false;
      this.send();
    });
  }

  private send(): void {
    if (this.replay) return;
    this.target.setBlendshapes(this.named(this.weights), this.manual);
  }
}
