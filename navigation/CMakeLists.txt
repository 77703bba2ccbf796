# Camera paths and flight control (added with the navigation issue).
