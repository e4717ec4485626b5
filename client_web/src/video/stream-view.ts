// Page side of one video stream: a <canvas> whose drawing surface belongs to a decoder worker.
// Chunks go to the worker with their payload transferred, not copied twice.
import type { StatsSnapshot } from '../stats/stats';
import type { FromWorker, ToWorker } from './messages';
import type { PipelineCounters } from './pipeline';
import DecoderWorker from './decoder.worker.ts?worker';

export interface StreamReport {
  snapshot: StatsSnapshot;
  counters: PipelineCounters;
  lastFrameId: number;
  decodeUs: number;
  lastError: string;
}

export class StreamView {
  readonly canvas: HTMLCanvasElement;
  private readonly worker: Worker;
  private snapshotId = 0;
  private readonly snapshots = new Map<number, (img: ImageData | null) => void>();
  report: StreamReport | null = null;
  latencies: number[] = []; // every latency sample since the page started (for measurement)
  private lastAckedFrame = -1;

  constructor(
    readonly streamId: number,
    private readonly onKeyframeRequest: (reason: string) => void,
    private readonly onDisplayed: (frameId: number, decodeUs: number) => void,
  ) {
    this.canvas = document.createElement('canvas');
    this.canvas.className = 'video';
    this.canvas.width = 512;
    this.canvas.height = 512;
    const offscreen = this.canvas.transferControlToOffscreen();
    this.worker = new DecoderWorker();
    this.worker.onmessage = (ev: MessageEvent<FromWorker>) => this.onWorker(ev.data);
    this.post({ type: 'init', canvas: offscreen, streamId }, [offscreen]);
  }

  configure(codec: 'h264' | 'jpeg', codecString: string, width: number, height: number): void {
    this.post({ type: 'config', codec, codecString, width, height });
  }

  chunk(frameId: number, keyframe: boolean, captureMs: number, receivedMs: number, data: Uint8Array): void {
    // The protobuf payload is a view into the message buffer; copy it out once and transfer.
    const copy = data.slice().buffer as ArrayBuffer;
    this.post({ type: 'chunk', frameId, keyframe, captureMs, receivedMs, data: copy }, [copy]);
  }

  // The pixels currently on the canvas (for tests and screenshots of the decoded picture).
  snapshot(): Promise<ImageData | null> {
    const id = ++this.snapshotId;
    return new Promise((resolve) => {
      this.snapshots.set(id, resolve);
      this.post({ type: 'snapshot', id });
    });
  }

  close(): void {
    this.post({ type: 'close' });
    this.worker.terminate();
    for (const r of this.snapshots.values()) r(null);
    this.snapshots.clear();
  }

  private post(m: ToWorker, transfer: Transferable[] = []): void {
    this.worker.postMessage(m, transfer);
  }

  private onWorker(m: FromWorker): void {
    switch (m.type) {
      case 'keyframe':
        this.onKeyframeRequest(m.reason);
        break;
      case 'stats':
        this.report = m;
        if (this.latencies.length < 500_000) this.latencies.push(...m.latencies);
        if (m.lastFrameId >= 0 && m.lastFrameId !== this.lastAckedFrame) {
          this.lastAckedFrame = m.lastFrameId;
          this.onDisplayed(m.lastFrameId, m.decodeUs);
        }
        break;
      case 'snapshot': {
        const r = this.snapshots.get(m.id);
        this.snapshots.delete(m.id);
        r?.(m.data ? new ImageData(m.data, m.width, m.height) : null);
        break;
      }
      case 'error':
        console.warn(`stream ${this.streamId}: ${m.message}`);
        break;
    }
  }
}
