base: &b {id: x}
rooms:
  - *b
  - {<<: *b, token: t}
