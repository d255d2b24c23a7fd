/* Included by cpp.ray. */
#define LEVEL 2
surface ball ambient .1 .05 0 diffuse .8 .5 .2 specular .4 .4 .4 specpow 30
#define BALL(x, y) sphere ball .7 x y .7
