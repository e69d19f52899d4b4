name: tiny
tension: {min: 0.5, max: 50}
