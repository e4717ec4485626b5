server:
  port: 0
render: {fps: 60, width: 64, height: 64}
rooms:
  - id: r
    avatars: [{id: a}]
render.fps=30
server.port=9
