uint8 COAST=0
uint8 POWERED=1
uint8 type
float64 t_start_s
float64 t_end_s
