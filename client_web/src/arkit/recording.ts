// Reads a mocap recording CSV for replay from the browser: splatcast's own recording CSV
// (a header of ARKit names plus pose and timestamp columns) and Live Link Face CSV ("Timecode",
// "BlendShapeCount", "EyeBlinkLeft", ...). Columns are matched by name, so the order does not
// matter; names may be Swift names, raw names ("eyeBlink_L") or capitalised.
import { BLENDSHAPE_NAMES, NUM_BLENDSHAPES } from './blendshapes';

export interface RecordedFrame {
  timeS: number; // from the start of the recording
  weights: Float32Array; // canonical order
  headRotation: [number, number, number] | null; // pitch, yaw, roll (radians)
}

export interface Recording {
  frames: RecordedFrame[];
  durationS: number;
  matchedBlendshapes: number;
}

const RAW_SUFFIX: Array<[RegExp, string]> = [
  [/_L$/, 'Left'],
  [/_R$/, 'Right'],
];

// Canonical index of a column name, or -1.
export function blendshapeIndex(column: string): number {
  let name = column.trim();
  for (const [re, rep] of RAW_SUFFIX) name = name.replace(re, rep);
  if (name.length === 0) return -1;
  name = name[0].toLowerCase() + name.slice(1);
  return (BLENDSHAPE_NAMES as readonly string[]).indexOf(name);
}

// "13:13:04:31.652" (Live Link Face: hours:minutes:seconds:frame.subframe at `fps`) or plain seconds.
export function parseTime(value: string, unit: 's' | 'ms' | 'us', fps: number): number {
  const v = value.trim();
  if (v.includes(':')) {
    const parts = v.split(':').map(Number);
    if (parts.some((p) => !Number.isFinite(p)) || parts.length < 3 || parts.length > 4) return NaN;
    const [h, m, s, f = 0] = parts;
    return h * 3600 + m * 60 + s + f / fps;
  }
  const n = Number(v);
  if (v === '' || !Number.isFinite(n)) return NaN;
  return unit === 'ms' ? n / 1000 : unit === 'us' ? n / 1e6 : n;
}

function timeColumn(header: string[]): { index: number; unit: 's' | 'ms' | 'us' } | null {
  const lower = header.map((h) => h.trim().toLowerCase());
  const preferred = ['timestamp_s', 'time_s', 'timestamp', 'time', 'timecode', 'timestamp_ms', 'time_ms',
    'timestamp_us', 'time_us'];
  for (const p of preferred) {
    const i = lower.indexOf(p);
    if (i >= 0) return { index: i, unit: p.endsWith('_ms') ? 'ms' : p.endsWith('_us') ? 'us' : 's' };
  }
  return null;
}

export function parseRecordingCsv(text: string, fallbackFps = 60): Recording {
  const lines = text.split(/\r?\n/).filter((l) => l.trim().length > 0 && !l.startsWith('#'));
  if (lines.length < 2) throw new Error('recording CSV: needs a header line and at least one frame');
  const header = lines[0].split(',');
  const columns = header.map(blendshapeIndex);
  const matched = new Set(columns.filter((c) => c >= 0)).size;
  if (matched === 0) {
    throw new Error(`recording CSV: no column of the header names an ARKit blendshape (${header.slice(0, 4).join(',')}...)`);
  }
  const time = timeColumn(header);
  const lower = header.map((h) => h.trim().toLowerCase());
  // splatcast: head_pitch/head_yaw/head_roll; Live Link Face: HeadPitch/HeadYaw/HeadRoll.
  const pose = ['pitch', 'yaw', 'roll'].map((a) => {
    const i = lower.indexOf(`head_${a}`);
    return i >= 0 ? i : lower.indexOf(`head${a}`);
  });
  const frames: RecordedFrame[] = [];
  let t0 = NaN;
  for (let li = 1; li < lines.length; li++) {
    const cells = lines[li].split(',');
    if (cells.length < header.length) {
      throw new Error(`recording CSV line ${li + 1}: ${cells.length} values, the header has ${header.length}`);
    }
    const weights = new Float32Array(NUM_BLENDSHAPES);
    for (let c = 0; c < columns.length; c++) {
      const idx = columns[c];
      if (idx < 0) continue;
      const v = Number(cells[c]);
      if (!Number.isFinite(v)) {
        throw new Error(`recording CSV line ${li + 1}, column '${header[c]}': '${cells[c]}' is not a number`);
      }
      weights[idx] = Math.min(1, Math.max(0, v));
    }
    let t = time ? parseTime(cells[time.index], time.unit, fallbackFps) : NaN;
    if (!Number.isFinite(t)) t = (li - 1) / fallbackFps;
    if (!Number.isFinite(t0)) t0 = t;
    // A pose group the frame lacks is left empty.
    const poseCells = pose.map((i) => (i >= 0 ? cells[i].trim() : ''));
    const headRotation = poseCells.every((c) => c !== '' && Number.isFinite(Number(c)))
      ? (poseCells.map(Number) as [number, number, number])
      : null;
    frames.push({ timeS: Math.max(0, t - t0), weights, headRotation });
  }
  // A recording whose time column never advances (Face Cap rows with every timestamp_s 0) would
  // end at once: pace it by the frame rate instead.
  if (frames.length > 1 && frames[frames.length - 1].timeS === 0) {
    for (let i = 0; i < frames.length; i++) frames[i].timeS = i / fallbackFps;
  }
  // Timestamps that go backwards (a clock wrap) would stall playback: keep them monotonic.
  for (let i = 1; i < frames.length; i++) {
    if (frames[i].timeS < frames[i - 1].timeS) frames[i].timeS = frames[i - 1].timeS;
  }
  return { frames, durationS: frames[frames.length - 1].timeS, matchedBlendshapes: matched };
}

// Index of the frame to show at `elapsedS` (the last frame whose time is <= elapsedS).
export function frameAt(rec: Recording, elapsedS: number): number {
  let lo = 0;
  let hi = rec.frames.length - 1;
  if (elapsedS <= rec.frames[0].timeS) return 0;
  while (lo < hi) {
    const mid = (lo + hi + 1) >> 1;
    if (rec.frames[mid].timeS <= elapsedS) lo = mid;
    else hi = mid - 1;
  }
  return lo;
}
