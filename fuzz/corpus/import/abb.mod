MODULE Calib
  ! comment
  CONST robtarget p1:=[[10,20,30],[0.707106781,0,0,0.707106781],[0,0,0,0],[9E+09,9E+09,9E+09,9E+09,9E+09,9E+09]];
  PERS robtarget Target_2:=
    [[1,2,3],[1,0,0,0],[0,-1,0,1],
     [9E9,9E9,9E9,9E9,9E9,9E9]];
ENDMODULE
