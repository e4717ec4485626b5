import { existsSync, readFileSync } from 'node:fs';
import { resolve } from 'node:path';
import { describe, expect, it } from 'vitest';
import { indexOf } from '../../src/arkit/blendshapes';
import { blendshapeIndex, frameAt, parseRecordingCsv, parseTime } from '../../src/arkit/recording';

const LLF = resolve(__dirname, '../../../../shared/data/livelinkface/alex_rom_3.csv');

describe('recording CSV', () => {
  it('matches Swift, raw and capitalised column names', () => {
    expect(blendshapeIndex('jawOpen')).toBe(17);
    expect(blendshapeIndex('JawOpen')).toBe(17);
    expect(blendshapeIndex('eyeBlink_L')).toBe(0);
    expect(blendshapeIndex('EyeBlinkRight')).toBe(7);
    expect(blendshapeIndex('timestamp_s')).toBe(-1);
    expect(blendshapeIndex('')).toBe(-1);
  });

  it('parses seconds, milliseconds and Live Link Face timecodes', () => {
    expect(parseTime('1.5', 's', 60)).toBe(1.5);
    expect(parseTime('1500', 'ms', 60)).toBe(1.5);
    expect(parseTime('01:02:03:30.000', 's', 60)).toBeCloseTo(3723.5, 9);
    expect(parseTime('x', 's', 60)).toBeNaN();
    expect(parseTime('1:2', 's', 60)).toBeNaN();
  });

  it('reads a splatcast-style CSV by column name, in any column order', () => {
    const csv = 'timestamp_s,jawOpen,eyeBlinkLeft,head_pitch\n10.0,0.5,0.1,0\n10.5,1.2,0,0\n11.0,-0.1,1,0\n';
    const r = parseRecordingCsv(csv);
    expect(r.frames.length).toBe(3);
    expect(r.matchedBlendshapes).toBe(2);
    expect(r.durationS).toBeCloseTo(1.0, 9);
    expect(r.frames.map((f) => f.timeS)).toEqual([0, 0.5, 1]);
    expect(r.frames[0].weights[indexOf('jawOpen')]).toBeCloseTo(0.5, 6);
    expect(r.frames[1].weights[indexOf('jawOpen')]).toBe(1); // clamped
    expect(r.frames[2].weights[indexOf('jawOpen')]).toBe(0);
    expect(r.frames[2].weights[indexOf('eyeBlinkLeft')]).toBe(1);
    expect(frameAt(r, 0.74)).toBe(1);
    expect(frameAt(r, -1)).toBe(0);
    expect(frameAt(r, 99)).toBe(2);
  });

  it('reads the head pose of splatcast recordings, empty when the frame has none', () => {
    const csv = 'timestamp_s,receive_time_us,sequence,head_pitch,head_yaw,head_roll,jawOpen\n' +
      '0,1,1,0.1,-0.2,0.3,0.5\n0.1,2,2,,,,0.6\n';
    const r = parseRecordingCsv(csv);
    expect(r.frames[0].headRotation).toEqual([0.1, -0.2, 0.3]);
    expect(r.frames[1].headRotation).toBeNull();
  });

  it('paces a Face Cap recording whose timestamps are all 0 by the frame rate', () => {
    const rows = Array.from({ length: 120 }, () => '0,0.5,0.1').join('\n');
    const r = parseRecordingCsv(`timestamp_s,jawOpen,eyeBlinkLeft\n${rows}\n`, 60);
    expect(r.frames.length).toBe(120);
    expect(r.durationS).toBeCloseTo(119 / 60, 9); // not 0: a replay of it would stop at once
    expect(frameAt(r, 1.0)).toBe(60);
  });

  it('falls back to a fixed rate without a time column', () => {
    const r = parseRecordingCsv('jawOpen\n0\n0.5\n1\n', 50);
    expect(r.frames.map((f) => f.timeS)).toEqual([0, 0.02, 0.04]);
  });

  it('names the line and column of bad input', () => {
    expect(() => parseRecordingCsv('jawOpen')).toThrow(/header line and at least one frame/);
    expect(() => parseRecordingCsv('a,b\n1,2\n')).toThrow(/no column of the header names an ARKit blendshape/);
    expect(() => parseRecordingCsv('time,jawOpen\n0,0.5\n1,abc\n')).toThrow(/line 3, column 'jawOpen': 'abc'/);
    expect(() => parseRecordingCsv('time,jawOpen\n0\n')).toThrow(/line 2: 1 values, the header has 2/);
  });

  it.skipIf(!existsSync(LLF))('reads the shared Live Link Face take', () => {
    const text = readFileSync(LLF, 'utf8');
    const r = parseRecordingCsv(text);
    const lines = text.trim().split('\n');
    expect(r.frames.length).toBe(lines.length - 1);
    expect(r.matchedBlendshapes).toBe(52);
    expect(r.frames[0].headRotation).not.toBeNull();
    // The first data row's JawOpen, read straight from the text.
    const header = lines[0].split(',');
    const first = lines[1].split(',');
    expect(r.frames[0].weights[indexOf('jawOpen')]).toBeCloseTo(Number(first[header.indexOf('JawOpen')]), 6);
    // A take at about 60 frames per second: duration matches the frame count.
    expect(r.durationS).toBeGreaterThan(0);
    expect(r.frames.length / r.durationS).toBeGreaterThan(20);
    expect(r.frames.length / r.durationS).toBeLessThan(130);
  });
});
