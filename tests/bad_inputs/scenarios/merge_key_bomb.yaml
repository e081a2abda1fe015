# << merge keys that multiply at each level
# expect: at most 100000 values
m0: &m0 {k0: 0, k1: 1, k2: 2, k3: 3, k4: 4, k5: 5, k6: 6, k7: 7}
m1: &m1
  <<: [*m0, *m0, *m0, *m0, *m0, *m0, *m0, *m0, *m0]
m2: &m2
  <<: [*m1, *m1, *m1, *m1, *m1, *m1, *m1, *m1, *m1]
m3: &m3
  <<: [*m2, *m2, *m2, *m2, *m2, *m2, *m2, *m2, *m2]
m4: &m4
  <<: [*m3, *m3, *m3, *m3, *m3, *m3, *m3, *m3, *m3]
m5: &m5
  <<: [*m4, *m4, *m4, *m4, *m4, *m4, *m4, *m4, *m4]
m6: &m6
  <<: [*m5, *m5, *m5, *m5, *m5, *m5, *m5, *m5, *m5]
m7: &m7
  <<: [*m6, *m6, *m6, *m6, *m6, *m6, *m6, *m6, *m6]
m8: &m8
  <<: [*m7, *m7, *m7, *m7, *m7, *m7, *m7, *m7, *m7]
m9: &m9
  <<: [*m8, *m8, *m8, *m8, *m8, *m8, *m8, *m8, *m8]
