loop: {rate_hz: nan}
