// Orbit camera state of one avatar, changed by dragging (yaw/pitch), the wheel or pinch (zoom)
// and the keyboard. Limits keep the head in view.
export interface Orbit {
  yawDeg: number;
  pitchDeg: number;
  distance: number; // metres; 0 means the server's default framing
}

// The server reports its effective camera in RoomState (the default framing is 1 m); this is only
// the fallback for a server that sends 0.
export const DEFAULT_DISTANCE = 1.0;
export const LIMITS = { pitch: 60, yaw: 180, minDistance: 0.25, maxDistance: 2.0 };

export function orbitFrom(cam: Partial<Orbit> | undefined): Orbit {
  return { yawDeg: cam?.yawDeg ?? 0, pitchDeg: cam?.pitchDeg ?? 0, distance: cam?.distance ?? 0 };
}

export function rotate(o: Orbit, dYawDeg: number, dPitchDeg: number): Orbit {
  let yaw = o.yawDeg + dYawDeg;
  yaw = ((((yaw + 180) % 360) + 360) % 360) - 180; // wrap into [-180, 180)
  const pitch = Math.max(-LIMITS.pitch, Math.min(LIMITS.pitch, o.pitchDeg + dPitchDeg));
  return { ...o, yawDeg: yaw, pitchDeg: pitch };
}

// factor > 1 moves away.
export function zoom(o: Orbit, factor: number): Orbit {
  const d = (o.distance > 0 ? o.distance : DEFAULT_DISTANCE) * factor;
  return { ...o, distance: Math.max(LIMITS.minDistance, Math.min(LIMITS.maxDistance, d)) };
}

// Drag in pixels on an element `size` pixels wide -> degrees (a full width = 180 degrees).
export function dragToDegrees(dxPx: number, dyPx: number, sizePx: number): [number, number] {
  const k = 180 / Math.max(1, sizePx);
  return [-dxPx * k, dyPx * k];
}
