server:
  port: 8080
  static_dir: client_web/dist
  # tls_cert: /etc/splatcast/cert.pem   # WebCodecs needs HTTPS away from localhost
  # tls_key: /etc/splatcast/key.pem
render:
  fps: 30
  width: 512
  height: 512
  smoothing: true
encode:
  bitrate_kbps: 2500
recording:
  dir: /var/lib/splatcast/recordings
rooms:
  - id: studio
    token: s3cret-room-token
    avatars:
      - id: alice
        source: avatar
        avatar_dir: /srv/avatars/alice
        model: /srv/flame/model.npz
        mapper: /srv/avatars/alice/mapper.npz
      - id: bob
        source: synthetic
ingest:
  listeners:
    - name: alice-phone
      protocol: facecap
      port: 9000
      avatar: alice
      allowed_senders: ["192.168.1.0/24"]
    - name: llf
      protocol: livelink
      port: 11111
      senders:
        - sender: 192.168.1.31
          avatar: bob
