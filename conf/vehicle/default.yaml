# The vehicle driven through the commutes (pmodes.campaign.CaseOptions.vehicle_id).
vehicle_id: null       # a bundled vehicle id (pmodes.vehicle.load_vehicle); null = pmodes.drive.default_vehicle()
