loop:
  rate_hz: 1000
sources:
  - name: a
    id: 1
