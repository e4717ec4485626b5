import { describe, expect, it } from 'vitest';
import { isRouteHash, parseInvite, parseRoute, routeHash, webSocketUrl } from '../../src/config';
import { LIMITS, dragToDegrees, orbitFrom, rotate, zoom } from '../../src/ui/orbit';

describe('routes', () => {
  it('parse lobby, grid and focus', () => {
    expect(parseRoute('').view).toBe('lobby');
    expect(parseRoute('#/')).toMatchObject({ view: 'lobby' });
    expect(parseRoute('#/room/demo?token=t%20x&name=Ann')).toMatchObject({
      view: 'room', room: 'demo', avatar: null, token: 't x', name: 'Ann', codec: 'auto' });
    expect(parseRoute('#/room/demo/alice?codec=jpeg')).toMatchObject({ room: 'demo', avatar: 'alice', codec: 'jpeg' });
  });

  it('round-trip through routeHash', () => {
    const h = routeHash({ room: 'team a', avatar: 'bob', token: 's&t', admin: 'k', name: 'Z' });
    expect(parseRoute(h)).toMatchObject({ room: 'team a', avatar: 'bob', token: 's&t', admin: 'k', name: 'Z' });
  });

  it('read invite links, hashes and bare names', () => {
    expect(parseInvite('https://host:8080/#/room/demo?token=abc')).toEqual({ room: 'demo', token: 'abc' });
    expect(parseInvite('#/room/r1')).toEqual({ room: 'r1', token: '' });
    expect(parseInvite('demo')).toEqual({ room: 'demo', token: '' });
    expect(parseInvite('https://host/#/')).toBeNull();
    expect(parseInvite('not a room!')).toBeNull();
    expect(parseInvite('   ')).toBeNull();
  });

  it('tell routes from in-page anchors (the skip link\'s #main must not leave the room)', () => {
    expect(isRouteHash('')).toBe(true);
    expect(isRouteHash('#/')).toBe(true);
    expect(isRouteHash('#/room/demo/demo')).toBe(true);
    expect(isRouteHash('#main')).toBe(false);
  });

  it('point the WebSocket at the page host, wss under https', () => {
    const loc = (href: string) => new URL(href) as unknown as Location;
    expect(webSocketUrl(loc('http://127.0.0.1:8080/#/room/demo'))).toBe('ws://127.0.0.1:8080/');
    expect(webSocketUrl(loc('https://avatars.example/'))).toBe('wss://avatars.example/');
    expect(webSocketUrl(loc('http://a/?ws=ws://b:1/x'))).toBe('ws://b:1/x');
    expect(webSocketUrl(loc('https://h/#/room/x'), 'team a')).toBe('wss://h/?room=team%20a');
  });
});

describe('orbit', () => {
  it('wraps yaw, clamps pitch and distance', () => {
    const o = { yawDeg: 170, pitchDeg: 50, distance: 0 };
    expect(rotate(o, 20, 20)).toEqual({ yawDeg: -170, pitchDeg: LIMITS.pitch, distance: 0 });
    expect(zoom(o, 100).distance).toBe(LIMITS.maxDistance);
    expect(zoom(o, 0.01).distance).toBe(LIMITS.minDistance);
    expect(zoom({ ...o, distance: 1 }, 0.5).distance).toBe(0.5);
  });

  it('"zoom out" moves away from the server\'s camera, never closer', () => {
    // The server reports the effective camera (1 m by default); zooming out must grow it.
    const server = orbitFrom({ yawDeg: 0, pitchDeg: 0, distance: 1.0 });
    expect(zoom(server, 1.15).distance).toBeGreaterThan(1.0);
    // A server that reports 0 ("default") is taken as 1 m, its default framing.
    expect(zoom({ yawDeg: 0, pitchDeg: 0, distance: 0 }, 1.15).distance).toBeGreaterThan(1.0);
  });

  it('a drag across the full width turns half a circle', () => {
    expect(dragToDegrees(400, 0, 400)).toEqual([-180, 0]);
    expect(dragToDegrees(0, -40, 400)).toEqual([-0, -18]);
  });
});
