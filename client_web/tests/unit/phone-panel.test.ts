// Which listeners the "Connect your phone" panel shows for an avatar, and what its QR codes hold.
import { create } from '@bufbuild/protobuf';
import { describe, expect, it } from 'vitest';
import { MocapStatusSchema } from '../../src/gen/splatcast/v1/server_pb';
import { APPS, appOf, listenersFor, qrText } from '../../src/ui/phone-panel';

describe('phone panel', () => {
  const status = create(MocapStatusSchema, {
    listeners: [
      { name: 'fc', protocol: 'facecap', port: 9000, hosts: ['192.168.1.5'], avatarId: 'alice' },
      { name: 'llf', protocol: 'livelink', port: 11111, hosts: ['192.168.1.5'], avatarId: '', boundAvatarIds: ['bob', 'alice'] },
      { name: 'vmc', protocol: 'vmc', port: 39539, hosts: ['192.168.1.5'], avatarId: 'bob' },
    ],
  });

  it('lists the listeners that feed the avatar, by default avatar or per-sender binding', () => {
    expect(listenersFor(status, 'alice').map((l) => l.name)).toEqual(['fc', 'llf']);
    expect(listenersFor(status, 'bob').map((l) => l.name)).toEqual(['llf', 'vmc']);
    expect(listenersFor(status, 'nobody')).toEqual([]);
    expect(listenersFor(null, 'alice')).toEqual([]);
  });

  it('names every supported app with its settings, and encodes host:port in the QR code', () => {
    for (const p of ['facecap', 'livelink', 'ifacialmocap', 'vmc']) expect(APPS[p].steps.length).toBeGreaterThan(20);
    expect(appOf('livelink').steps).toMatch(/Stream Head Rotation/);
    expect(appOf('other').name).toBe('other');
    expect(qrText('192.168.1.5', 9000)).toBe('192.168.1.5:9000');
  });
});
