# Osculating classical orbit elements (angles in degrees, semimajor axis in km).
# true_anomaly_free: the anomaly is not specified (a free departure/arrival point).
float64 a_km
float64 e
float64 i_deg
float64 raan_deg
float64 argp_deg
float64 true_anomaly_deg
bool true_anomaly_free
