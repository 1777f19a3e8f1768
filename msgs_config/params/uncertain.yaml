# The uncertain slave of Eq. 26 (up to 60 % parameter uncertainty): overlay on default.yaml.
slave:
  ros__parameters:
    preset: uncertain           # l1 = l2 = 0.15 m, m1 = 0.7 kg, m2 = 0.4 kg
